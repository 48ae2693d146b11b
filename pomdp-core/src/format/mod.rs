//! Model files: Cassandra's `.POMDP` format and the native RON form, chosen
//! by file extension.

pub mod pomdp;
pub mod ron_file;

use std::path::Path;

/// The `.POMDP` module's name before it was split by concern; kept so that
/// paths into it still resolve.
pub use self::pomdp as pomdp_file;
pub use self::pomdp::{Parsed, Warning, parse_pomdp, write_pomdp};
pub use ron_file::{parse_ron, write_ron};

use crate::error::{Error, Result, SourcePos};
use crate::model::Pomdp;

/// The model file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelFormat {
    /// Cassandra's `.POMDP` text format (`.pomdp`, `.POMDP`).
    Cassandra,
    /// The native RON form (`.ron`).
    Ron,
}

impl ModelFormat {
    /// The format named by a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("pomdp") => Ok(Self::Cassandra),
            Some("ron") => Ok(Self::Ron),
            _ => Err(Error::UnsupportedExtension {
                path: path.to_path_buf(),
                expected: "`.pomdp`, `.POMDP` or `.ron`",
            }),
        }
    }
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let valid_up_to = e.utf8_error().valid_up_to();
        // Lossless: the bytes up to `valid_up_to` are valid UTF-8.
        let prefix = String::from_utf8_lossy(&e.as_bytes()[..valid_up_to]);
        Error::parse(
            SourcePos::at_offset(path.display().to_string(), &prefix, valid_up_to),
            "the file is not text: invalid UTF-8 (is it a binary file?)",
        )
    })
}

/// Reads a model file, choosing the format by extension.
pub fn load_model(path: &Path) -> Result<Parsed> {
    let format = ModelFormat::from_path(path)?;
    let text = read_text(path)?;
    let name = path.display().to_string();
    match format {
        ModelFormat::Cassandra => parse_pomdp(&text, &name),
        ModelFormat::Ron => Ok(Parsed {
            model: parse_ron(&text, &name)?,
            warnings: Vec::new(),
        }),
    }
}

/// Writes a model file, choosing the format by extension.
pub fn save_model(model: &Pomdp, path: &Path) -> Result<()> {
    let text = match ModelFormat::from_path(path)? {
        ModelFormat::Cassandra => write_pomdp(model),
        ModelFormat::Ron => write_ron(model)?,
    };
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}
