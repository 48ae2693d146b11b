//! Model files: Cassandra's `.POMDP` format, SARSOP's POMDPX (XML) and the
//! native RON form, chosen by file extension; and [`by_extension`], which every crate of the toolkit
//! uses to choose a file format from a name.

mod atomic;
pub(crate) mod footprint;
pub mod pomdp;
pub mod pomdpx;
pub mod ron_file;

use std::path::Path;

/// The `.POMDP` module's name before it was split by concern; kept so that
/// paths into it still resolve.
pub use self::pomdp as pomdp_file;
pub use self::pomdp::{Parsed, Warning, parse_pomdp, parse_pomdp_with, write_pomdp};
pub use self::pomdpx::{parse_pomdpx, parse_pomdpx_with, write_pomdpx};
pub use atomic::{folder_of, write_atomically, write_atomically_with};
pub use ron_file::{parse_ron, parse_ron_with, write_ron};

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

/// How the model readers may use the machine: the memory a read may take.
///
/// [`ReadOptions::default`] gives [`system_memory_budget`]; tests and
/// callers that read untrusted files may set a smaller budget.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Error, ReadOptions, parse_pomdp_with};
///
/// // A short file that declares ten million (state, action) rows: its
/// // transition and observation tables would take far more than 16 MiB.
/// let text = "states: 10000\nactions: 1000\nobservations: 1\nT: * identity\n";
/// let e = parse_pomdp_with(text, "big.pomdp", &ReadOptions::with_memory_budget(16 << 20)).unwrap_err();
/// assert!(matches!(e, Error::MemoryBudget { budget: 16777216, .. }), "{e}");
/// assert!(
///     e.to_string()
///         .starts_with("big.pomdp:4:1: the model declared (10000 states, 1000 actions, 1 observation) would need about"),
///     "{e}"
/// );
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// The most memory, in bytes, that reading one model may take by the
    /// reader's estimate: the text, the model and the reader's working
    /// storage together. A file whose declared sizes, statements or length
    /// imply more is refused with [`Error::MemoryBudget`] before the memory
    /// is allocated.
    pub memory_budget: u64,
}

impl Default for ReadOptions {
    /// The [`system_memory_budget`].
    fn default() -> Self {
        Self {
            memory_budget: system_memory_budget(),
        }
    }
}

impl ReadOptions {
    /// Options with a memory budget of `bytes`.
    pub fn with_memory_budget(bytes: u64) -> Self {
        Self { memory_budget: bytes }
    }
}

/// The physical memory assumed where the system does not say
/// (`/proc/meminfo` is Linux's): 8 GiB, so a 4 GiB budget.
const ASSUMED_MEMORY: u64 = 8 << 30;

/// The default memory budget of the model readers: half of the memory
/// this process may use, the least of the physical memory (`MemTotal` of
/// `/proc/meminfo`), the address-space limit (`ulimit -v`) and the memory
/// limit of its control group, where the system gives them; half of 8 GiB
/// where it gives none. Read once per process.
pub fn system_memory_budget() -> u64 {
    static BUDGET: std::sync::OnceLock<u64> = std::sync::OnceLock::new();
    *BUDGET.get_or_init(|| {
        let read = |path: &str| std::fs::read_to_string(path).ok();
        let physical = read("/proc/meminfo").and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            kib.checked_mul(1024)
        });
        // `Max address space  <soft> <hard> bytes`; `unlimited` parses as none.
        let address_space = read("/proc/self/limits").and_then(|text| {
            let line = text.lines().find(|l| l.starts_with("Max address space"))?;
            line.split_whitespace().nth(3)?.parse::<u64>().ok()
        });
        // cgroup v2, then v1; `max` or a huge number when there is no limit.
        let group = [
            "/sys/fs/cgroup/memory.max",
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
        ]
        .into_iter()
        .find_map(|path| read(path)?.trim().parse::<u64>().ok());
        let least = [physical, address_space, group].into_iter().flatten().min();
        least.unwrap_or(ASSUMED_MEMORY) / 2
    })
}

/// The model file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelFormat {
    /// Cassandra's `.POMDP` text format (`.pomdp`, `.POMDP`).
    Cassandra,
    /// The native RON form (`.ron`).
    Ron,
    /// SARSOP's factored XML format (`.pomdpx`).
    Pomdpx,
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
            ("pomdpx", Self::Pomdpx),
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

/// The text of the file at `path`, refused with [`Error::MemoryBudget`]
/// when it is longer than `budget` bytes, before more than that is read.
fn read_text(path: &Path, budget: u64) -> Result<String> {
    use std::io::Read as _;
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let too_long = |length: u64| Error::MemoryBudget {
        pos: SourcePos::new(path.display().to_string(), 1, 1),
        what: "the file".to_string(),
        estimated: length,
        budget,
    };
    let length = file.metadata().map_err(io)?.len();
    if length > budget {
        return Err(too_long(length));
    }
    // The length may change, and a pipe has none: read at most one byte
    // more than the budget allows.
    let mut bytes = Vec::with_capacity(usize::try_from(length).unwrap_or(0));
    file.take(budget.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > budget {
        return Err(too_long(bytes.len() as u64));
    }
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
/// [`parse_pomdp`] or [`parse_pomdpx`]; a RON file has none.
///
/// Errors: [`Error::UnsupportedExtension`] for another extension,
/// [`Error::Io`] if the file cannot be read, [`Error::Parse`] for a
/// file that is not UTF-8 text or not a valid model, and
/// [`Error::MemoryBudget`] for a file or model larger than
/// [`system_memory_budget`] allows ([`load_model_with`] sets another).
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
    load_model_with(path, &ReadOptions::default())
}

/// [`load_model`] with `options`: a file longer than
/// [`ReadOptions::memory_budget`], or whose model would take more memory,
/// is refused with [`Error::MemoryBudget`] (see [`parse_pomdp_with`],
/// [`parse_pomdpx_with`] and [`parse_ron_with`]).
pub fn load_model_with(path: impl AsRef<Path>, options: &ReadOptions) -> Result<Parsed> {
    let path = path.as_ref();
    let format = ModelFormat::from_path(path)?;
    let text = read_text(path, options.memory_budget)?;
    let name = path.display().to_string();
    match format {
        ModelFormat::Cassandra => parse_pomdp_with(&text, &name, options),
        ModelFormat::Ron => parse_ron_with(&text, &name, options),
        ModelFormat::Pomdpx => parse_pomdpx_with(&text, &name, options),
    }
}

/// Writes a model file, choosing the format by extension as [`load_model`]
/// does, with [`write_pomdp`], [`write_pomdpx`] or [`write_ron`]; an existing file is
/// replaced atomically ([`write_atomically`]): a failed write leaves it as
/// it was. Reading the file back gives an equal model.
pub fn save_model(model: &Pomdp, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let text = match ModelFormat::from_path(path)? {
        ModelFormat::Cassandra => write_pomdp(model),
        ModelFormat::Ron => write_ron(model)?,
        ModelFormat::Pomdpx => write_pomdpx(model),
    };
    write_atomically(path, text.as_bytes()).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A character that XML 1.0 allows nowhere in a document, and its byte
/// offset in the text: see [`non_xml_char`]. Displayed as the reader's
/// error message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NonXmlChar {
    /// Byte offset of the character in the text.
    pub offset: usize,
    /// The character.
    pub character: char,
}

impl std::fmt::Display for NonXmlChar {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "character U+{:04X} ('{}') is not allowed in XML",
            u32::from(self.character),
            self.character.escape_debug()
        )
    }
}

/// The first character of `text` that XML 1.0 allows nowhere in a document:
/// a control character other than tab, line feed and carriage return, or
/// U+FFFE or U+FFFF (the `Char` production of the XML specification). The
/// toolkit's XML readers (POMDPX here, SARSOP's `.policy` files in
/// pomdp-solvers) refuse such a file with its position: a character like
/// that, kept in a name, could not be written back.
///
/// ```
/// use pomdp_core::format::{NonXmlChar, non_xml_char};
///
/// assert_eq!(non_xml_char("<a b=\"x\ty\"/>\r\n"), None);
/// let bad = non_xml_char("<a b=\"x\u{0}\"/>").unwrap();
/// assert_eq!(bad, NonXmlChar { offset: 7, character: '\u{0}' });
/// assert_eq!(bad.to_string(), "character U+0000 ('\\0') is not allowed in XML");
/// assert_eq!(non_xml_char("é\u{FFFF}").map(|b| b.offset), Some(2));
/// ```
pub fn non_xml_char(text: &str) -> Option<NonXmlChar> {
    // Bytes rather than characters: every such character starts with a
    // byte below 0x20, or is EF BF BE / EF BF BF, and a byte scan keeps up
    // with the reading of a gigabyte policy file.
    let bytes = text.as_bytes();
    let offset = bytes.iter().enumerate().position(|(i, &b)| {
        (b < 0x20 && !matches!(b, b'\t' | b'\n' | b'\r'))
            || (b == 0xEF && bytes.get(i + 1) == Some(&0xBF) && matches!(bytes.get(i + 2), Some(0xBE | 0xBF)))
    })?;
    let character = text[offset..].chars().next()?;
    Some(NonXmlChar { offset, character })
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
        assert_eq!(format("tiger.POMDPX"), Some(ModelFormat::Pomdpx));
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
