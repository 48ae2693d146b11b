//! Model files: Cassandra's `.POMDP` format and the native RON form, chosen
//! by file extension; and [`by_extension`], which every crate of the toolkit
//! uses to choose a file format from a name.

pub mod pomdp;
pub mod ron_file;

use std::path::Path;

/// The `.POMDP` module's name before it was split by concern; kept so that
/// paths into it still resolve.
pub use self::pomdp as pomdp_file;
pub use self::pomdp::{Parsed, Warning, parse_pomdp, write_pomdp};
pub use ron_file::{parse_ron, write_ron};

use crate::error::{Error, Result, SourcePos, UnsupportedExtension};
use crate::model::Pomdp;

/// The value that `choices` gives for `path`'s extension, compared without
/// regard to ASCII case (`.POMDP` and `.pomdp` are one format). Otherwise the
/// path and every extension of `choices`, for the caller's error.
///
/// ```
/// use std::path::Path;
/// use pomdp_core::format::by_extension;
///
/// let choices = [("svg", 1), ("png", 2)];
/// assert_eq!(by_extension(Path::new("plot.PNG"), &choices), Ok(2));
/// let e = by_extension(Path::new("plot.pdf"), &choices).unwrap_err();
/// assert_eq!(e.expected(), ".svg or .png");
/// ```
pub fn by_extension<T: Copy>(path: &Path, choices: &[(&'static str, T)]) -> Result<T, UnsupportedExtension> {
    let extension = path.extension().and_then(|e| e.to_str());
    extension
        .and_then(|ext| choices.iter().find(|(name, _)| name.eq_ignore_ascii_case(ext)))
        .map(|&(_, value)| value)
        .ok_or_else(|| UnsupportedExtension {
            path: path.to_path_buf(),
            accepted: choices.iter().map(|&(name, _)| name).collect(),
        })
}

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
        // `POMDP` matches like `pomdp`; it is listed so that messages name
        // the spelling the corpus uses.
        let choices = [
            ("pomdp", Self::Cassandra),
            ("POMDP", Self::Cassandra),
            ("ron", Self::Ron),
        ];
        by_extension(path, &choices).map_err(Error::UnsupportedExtension)
    }
}

/// `text` without a leading UTF-8 byte-order mark, which some editors
/// write and which is no part of either format's grammar. Positions are
/// then counted from the character after it, as the editor shows them.
pub(crate) fn without_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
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

/// Reads a model file, choosing the format by extension as
/// [`ModelFormat::from_path`] does. The warnings are those of
/// [`parse_pomdp`]; a RON file has none.
///
/// Errors: [`Error::UnsupportedExtension`] for another extension,
/// [`Error::Io`] if the file cannot be read, and [`Error::Parse`] for a
/// file that is not UTF-8 text or not a valid model.
///
/// # Examples
///
/// ```
/// use pomdp_core::{load_model, parse_pomdp, save_model};
///
/// let text = "discount: 0.9\nvalues: reward\nstates: 2\nactions: 1\nobservations: 1\n\
///             T: * uniform\nO: * uniform\nR: * : 1 : * : * -2\n";
/// let model = parse_pomdp(text, "m.pomdp")?.model;
/// let dir = std::env::temp_dir();
/// for name in ["pomdp-core-doc.ron", "pomdp-core-doc.POMDP"] {
///     let path = dir.join(format!("{}-{name}", std::process::id()));
///     save_model(&model, &path)?;
///     let back = load_model(&path)?;
///     std::fs::remove_file(&path).ok();
///     assert_eq!(back.model, model);
///     assert!(back.warnings.is_empty());
/// }
/// assert!(save_model(&model, &dir.join("m.txt")).is_err());
/// # Ok::<(), pomdp_core::Error>(())
/// ```
pub fn load_model(path: impl AsRef<Path>) -> Result<Parsed> {
    let path = path.as_ref();
    let format = ModelFormat::from_path(path)?;
    let text = read_text(path)?;
    let name = path.display().to_string();
    match format {
        ModelFormat::Cassandra => parse_pomdp(&text, &name),
        ModelFormat::Ron => parse_ron(&text, &name),
    }
}

/// Writes a model file, choosing the format by extension as [`load_model`]
/// does, with [`write_pomdp`] or [`write_ron`]; an existing file is
/// replaced. Reading the file back gives an equal model.
pub fn save_model(model: &Pomdp, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let text = match ModelFormat::from_path(path)? {
        ModelFormat::Cassandra => write_pomdp(model),
        ModelFormat::Ron => write_ron(model)?,
    };
    std::fs::write(path, text).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_formats_by_extension_in_any_case() {
        let format = |p: &str| ModelFormat::from_path(Path::new(p)).ok();
        assert_eq!(format("a/tiger.95.POMDP"), Some(ModelFormat::Cassandra));
        assert_eq!(format("tiger.Pomdp"), Some(ModelFormat::Cassandra));
        assert_eq!(format("m.RON"), Some(ModelFormat::Ron));
        // Only the last extension counts, and a name needs one.
        assert_eq!(format("m.pomdp.txt"), None);
        assert_eq!(format("pomdp"), None);
        let e = by_extension(Path::new("m.txt"), &[("ron", ())]).unwrap_err();
        assert_eq!(
            (e.path.as_path(), e.accepted.as_slice()),
            (Path::new("m.txt"), &["ron"][..])
        );
    }
}
