//! Policy files, chosen by extension:
//!
//! - `.alpha`, pomdp-solve's format: for each vector, a line with the
//!   action index, then a line with the vector, then a blank line;
//! - `.policy`, SARSOP's XML format:
//!   `<Policy version="0.1" type="value">`, one
//!   `<AlphaVector vectorLength=.. numObsValue="1" numVectors=..>`, and a
//!   `<Vector action=.. obsValue="0">v1 v2 ...</Vector>` per vector (read
//!   also as SARSOP's sparse `<SparseVector action=.. obsValue="0">` of
//!   `<Entry>index value</Entry>`);
//! - `.ron`, the native form.
//!
//! # What the vectors bound, and who made them
//!
//! A policy's [`BoundKind`] and solver name are kept where the format has
//! room for them without upsetting other readers:
//!
//! - `.ron` has fields for both;
//! - `.policy` carries them as two attributes of `<Policy>`,
//!   `solver=".."` and `bound="lower|upper|none"` (no `bound` for a policy
//!   of unknown kind), which readers of SARSOP's format skip;
//! - `.alpha` cannot: pomdp-solve's reader takes the file as a bare stream
//!   of numbers and does not allow comments.
//!
//! A file that does not say, as an `.alpha` file or a `.policy` file of
//! SARSOP's, reads as [`BoundKind::Unknown`] from a solver named `file`:
//! its vectors' value is then no bound ([`pomdp_core::Policy::value`] is
//! `None`), and [`AlphaVectorPolicy::assuming`] supplies what the caller
//! knows (SARSOP's and pomdp-solve's vectors are lower bounds).
//!
//! ```
//! use pomdp_solvers::policy_file::{parse_alpha, parse_sarsop_policy, write_alpha, write_sarsop_policy};
//! use pomdp_solvers::{AlphaSet, AlphaVectorPolicy, BoundKind};
//!
//! let alphas = AlphaSet::from_vectors(2, [(0, vec![19.4, 19.4]), (1, vec![-90.0, 10.0])])?;
//! let qmdp = AlphaVectorPolicy::new("qmdp", BoundKind::Upper, alphas);
//! // SARSOP's XML keeps the solver and the bound kind...
//! assert_eq!(parse_sarsop_policy(&write_sarsop_policy(&qmdp), "q.policy")?, qmdp);
//! // ...pomdp-solve's format keeps the vectors only.
//! let back = parse_alpha(&write_alpha(&qmdp), "q.alpha")?;
//! assert_eq!((back.solver.as_str(), back.bound), ("file", BoundKind::Unknown));
//! assert_eq!(back.alphas, qmdp.alphas);
//! assert_eq!(back.assuming(BoundKind::Upper)?.bound, BoundKind::Upper);
//! # Ok::<(), pomdp_solvers::Error>(())
//! ```
//!
//! # The model a policy is for
//!
//! A policy made by a solver records its model's fingerprint
//! ([`crate::fingerprint`]: the sizes, a hash of the names and a hash of
//! the numbers), which `.ron` keeps as the field `model` and `.policy` as
//! five attributes of `<Policy>`, `modelStates`, `modelActions`,
//! `modelObservations`, `modelNames` and `modelNumbers` (the hashes as 16
//! hexadecimal digits). `.alpha` has no room for it. Loading a policy for a
//! model ([`read_policy_for`], [`AlphaVectorPolicy::check_fits`]) compares
//! them: another model is an error that says whether the sizes, the names
//! or the numbers differ, and a file without a fingerprint (an `.alpha`
//! file, SARSOP's `.policy` files, older files) is read with a warning.
//!
//! # What reading checks
//!
//! Every reader checks the file against what it declares, and a file cut
//! short is an error where the format can tell:
//!
//! - `.ron`: exactly `num_states` values per action, every value finite, at
//!   least one vector, and no field the format does not have;
//! - `.policy`: the elements in their places (one `<Policy>`, one
//!   `<AlphaVector>`, its vectors, nothing nested in a vector),
//!   `vectorLength` entries per vector, `numVectors` vectors where given,
//!   and the closing `</Policy>`;
//! - `.ron` and `.policy`: a recorded fingerprint whole, and the vectors
//!   fitting its sizes;
//! - `.alpha`: the same number of entries in every vector, each finite,
//!   and a line break after every vector line, so that a file that ends
//!   inside its last number (`24.` for `24.5`) is refused. A file cut
//!   exactly after a vector's line break cannot be told from a whole file
//!   of fewer vectors: the format has no count and no end mark.
//!   [`write_policy`] writes every format atomically (a temporary file,
//!   then a rename), so that a failed write leaves no such file.

use std::fmt::Write as _;
use std::path::Path;

use pomdp_core::format::by_extension;
use pomdp_core::{Pomdp, SourcePos, Warning};
use quick_xml::events::{BytesStart, Event};

use crate::alpha::{AlphaSet, count};
use crate::error::{Error, Result, echo};
use crate::fingerprint::{ModelFingerprint, hex_hash};
use crate::policy::{AlphaVectorPolicy, BoundKind};

/// The policy file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolicyFormat {
    /// pomdp-solve's `.alpha`.
    Alpha,
    /// SARSOP's `.policy` XML.
    Sarsop,
    /// The native `.ron`.
    Ron,
}

impl PolicyFormat {
    /// The format named by a path's extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        let choices = [("alpha", Self::Alpha), ("policy", Self::Sarsop), ("ron", Self::Ron)];
        by_extension(path, &choices).map_err(Error::UnsupportedExtension)
    }
}

fn file_error(file: &str, line: usize, column: usize, message: impl Into<String>) -> Error {
    Error::PolicyFile {
        pos: SourcePos::new(file, line, column),
        message: message.into(),
    }
}

/// Reads pomdp-solve `.alpha` text; `file` names it in error positions.
/// Lines starting with `#` are skipped. The format does not say what the
/// vectors bound nor who made them: the policy's bound is
/// [`BoundKind::Unknown`] and its solver `file` (see the
/// [module documentation](self)).
///
/// Every vector line must end with a line break, as every writer ends it:
/// a file that stops inside its last line (cut short, as by a write that
/// failed) is an error rather than a shorter or smaller last vector. A file
/// cut exactly after a vector's line break reads as its first vectors; the
/// format has no count nor end mark to tell it from a whole file (see the
/// [module documentation](self)).
///
/// # Examples
///
/// ```
/// use pomdp_solvers::policy_file::{parse_alpha, write_alpha};
///
/// let text = "0\n-81.5975 3.01448\n\n1\n3.01448 -81.5975\n";
/// let policy = parse_alpha(text, "tiger.alpha")?;
/// assert_eq!(policy.alphas.len(), 2);
/// assert_eq!((policy.alphas.action(1), &*policy.alphas.vector(1)), (1, &[3.01448, -81.5975][..]));
/// // Written back, the text reads as the same policy.
/// assert_eq!(parse_alpha(&write_alpha(&policy), "again.alpha")?, policy);
/// // A bad entry is an error at its line and column.
/// let error = parse_alpha("0\n1.0 x\n", "bad.alpha").unwrap_err();
/// assert!(error.to_string().starts_with("bad.alpha:2:5:"), "{error}");
/// // So is a file that ends inside its last number.
/// let error = parse_alpha("0\n-81.5975 3.01", "cut.alpha").unwrap_err();
/// assert!(error.to_string().starts_with("cut.alpha:2:1:"), "{error}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn parse_alpha(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    let mut vectors: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut pending: Option<usize> = None;
    let mut width: Option<usize> = None;
    let last_line = text.lines().count();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        // Each word with its column, in characters.
        let mut words = words_with_offsets(line).map(|(at, word)| (line[..at].chars().count() + 1, word));
        match pending {
            None => {
                let (col, _) = words.next().unwrap_or((1, ""));
                let action = trimmed.parse::<usize>().map_err(|_| {
                    file_error(
                        file,
                        line_no,
                        col,
                        format!("expected an action index, found `{}`", echo(trimmed)),
                    )
                })?;
                pending = Some(action);
            }
            Some(action) => {
                if line_no == last_line && !text.ends_with('\n') {
                    return Err(file_error(
                        file,
                        line_no,
                        1,
                        "the file ends inside this vector, without its line break: it is cut short",
                    ));
                }
                let mut v = Vec::new();
                for (k, (col, word)) in words.enumerate() {
                    let x = finite_number(word).ok_or_else(|| {
                        file_error(
                            file,
                            line_no,
                            col,
                            format!("entry {} of the vector: `{}` is not a finite number", k + 1, echo(word)),
                        )
                    })?;
                    v.push(x);
                }
                if let Some(w) = width
                    && w != v.len()
                {
                    return Err(file_error(
                        file,
                        line_no,
                        1,
                        format!("vector has {} entries, earlier vectors have {w}", v.len()),
                    ));
                }
                width = Some(v.len());
                vectors.push((action, v));
                pending = None;
            }
        }
    }
    if pending.is_some() {
        let pos = SourcePos::at_offset(file, text, text.len());
        return Err(Error::PolicyFile {
            pos,
            message: "the last action index has no vector: the file is cut short".into(),
        });
    }
    let Some(width) = width else {
        return Err(file_error(file, 1, 1, "no vectors in the file"));
    };
    Ok(AlphaVectorPolicy::new(
        UNNAMED_SOLVER,
        BoundKind::Unknown,
        AlphaSet::from_vectors(width, vectors)?,
    ))
}

/// The most entries that the `<SparseVector>`s of one `.policy` file may
/// fill in all (2^27, 1 GiB of `f64`): a sparse vector lists a few entries
/// but fills `vectorLength`, so that a small file could otherwise claim any
/// amount of memory.
pub const SPARSE_ENTRY_LIMIT: usize = 1 << 27;

/// The attributes of `<Policy>` that hold a [`ModelFingerprint`]: its sizes
/// and its two hashes.
const FINGERPRINT_ATTRIBUTES: [&str; 5] = [
    "modelStates",
    "modelActions",
    "modelObservations",
    "modelNames",
    "modelNumbers",
];

/// The solver name of a policy read from a file that does not name one.
const UNNAMED_SOLVER: &str = "file";

/// Writes pomdp-solve `.alpha` text, each entry printed so that it reads
/// back to the same `f64`. The text is the vectors alone, as pomdp-solve
/// reads them: the solver name and the bound kind are left out.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_core::Policy;
/// use pomdp_solvers::policy_file::{parse_alpha, write_alpha};
/// use pomdp_solvers::{Blind, BoundKind, Check, Horizon, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let mut blind = Blind::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut blind, &Termination::default().check()?, &mut [])?.policy;
/// let text = write_alpha(&policy);
/// // One vector per action: an action line, a vector line, a blank line.
/// assert_eq!(text.lines().count(), 3 * 3);
/// assert_eq!(text.lines().next(), Some("0"));
/// let back = parse_alpha(&text, "blind.alpha")?;
/// assert_eq!(back.alphas, policy.alphas);
/// // The file does not say that the vectors are a lower bound.
/// let b0 = model.start_belief();
/// assert!((policy.value(&b0).unwrap() + 20.0).abs() < 1e-9);
/// assert_eq!((back.bound, back.value(&b0)), (BoundKind::Unknown, None));
/// assert_eq!(back.assuming(BoundKind::Lower)?.value(&b0), policy.value(&b0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_alpha(policy: &AlphaVectorPolicy) -> String {
    let mut out = Vec::new();
    // Writing into memory cannot fail, and the text is ASCII.
    let _ = write_alpha_to(policy, &mut out);
    String::from_utf8(out).unwrap_or_default()
}

/// [`write_alpha`] into `w` as it goes, never holding the text whole.
pub fn write_alpha_to(policy: &AlphaVectorPolicy, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    for (a, v) in policy.alphas.iter() {
        writeln!(w, "{a}")?;
        write_numbers(w, &v)?;
        w.write_all(b"\n\n")?;
    }
    Ok(())
}

/// `v`'s entries, space-separated, each in the shortest form that reads
/// back to the same `f64`.
fn write_numbers(w: &mut dyn std::io::Write, v: &[f64]) -> std::io::Result<()> {
    for (i, x) in v.iter().enumerate() {
        if i > 0 {
            w.write_all(b" ")?;
        }
        write!(w, "{x:?}")?;
    }
    Ok(())
}

/// `text` as the value of an XML attribute in double quotes: the markup
/// characters as entities, and every character outside printable ASCII as a
/// character reference, which the file's ISO-8859-1 declaration cannot
/// garble and attribute normalisation leaves alone (a literal tab or line
/// break would read back as a space).
fn xml_attribute(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            ' '..='~' => out.push(c),
            _ => {
                let _ = write!(out, "&#{};", u32::from(c));
            }
        }
    }
    out
}

/// Reads SARSOP `.policy` XML; `file` names it in error positions. The
/// solver and the bound kind are those of the `solver` and `bound`
/// attributes of `<Policy>` ([`write_sarsop_policy`] writes them); a file
/// without them, as SARSOP writes, gives solver `file` and
/// [`BoundKind::Unknown`] (see the [module documentation](self)).
///
/// The file is checked against what it declares: one `<Policy>` holding one
/// `<AlphaVector>` holding the vectors, dense (`<Vector>`) or sparse
/// (`<SparseVector>` of `<Entry>index value</Entry>`, as SARSOP may write
/// them); each of `vectorLength` finite entries, `numVectors` of them where
/// the file gives it, `numObsValue` 1 and `obsValue` 0 where given (a flat
/// model's). Any other element, an element in the wrong place (a vector
/// inside a vector), text outside the vectors and a file that ends before
/// `</Policy>` are errors at the element's or the text's line and column.
///
/// # Examples
///
/// ```
/// use pomdp_solvers::BoundKind;
/// use pomdp_solvers::policy_file::parse_sarsop_policy;
///
/// let vectors = "<AlphaVector vectorLength=\"1\" numObsValue=\"1\" numVectors=\"1\">\
///     <Vector action=\"0\" obsValue=\"0\">2.5</Vector></AlphaVector></Policy>";
/// let marked = format!("<Policy version=\"0.1\" type=\"value\" solver=\"fib\" bound=\"upper\">{vectors}");
/// let p = parse_sarsop_policy(&marked, "fib.policy")?;
/// assert_eq!((p.solver.as_str(), p.bound), ("fib", BoundKind::Upper));
/// let sarsop = format!("<Policy version=\"0.1\" type=\"value\" model=\"m.pomdp\">{vectors}");
/// let p = parse_sarsop_policy(&sarsop, "sarsop.policy")?;
/// assert_eq!((p.solver.as_str(), p.bound), ("file", BoundKind::Unknown));
/// // A vector inside another is an error at the inner one.
/// let nested = "<Policy><AlphaVector vectorLength=\"1\">\n<Vector action=\"0\">1 <Vector action=\"1\">2</Vector></Vector>";
/// let error = parse_sarsop_policy(nested, "nested.policy").unwrap_err();
/// assert!(error.to_string().starts_with("nested.policy:2:22: <Vector> inside <Vector>"), "{error}");
/// # Ok::<(), pomdp_solvers::Error>(())
/// ```
pub fn parse_sarsop_policy(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut state = SarsopReader::new(text, file);
    if let Some(bad) = pomdp_core::format::non_xml_char(text) {
        return Err(state.error_at(bad.offset, bad.to_string()));
    }
    loop {
        let offset = usize::try_from(reader.buffer_position()).unwrap_or(usize::MAX);
        let event = reader.read_event().map_err(|e| {
            let at = usize::try_from(reader.error_position()).unwrap_or(usize::MAX);
            state.error_at(at, format!("malformed XML: {e}"))
        })?;
        match event {
            Event::Start(e) => {
                state.open(&e, offset)?;
            }
            Event::Empty(e) => {
                let element = state.open(&e, offset)?;
                state.close(element, offset)?;
            }
            Event::End(e) => {
                let name = e.name();
                let element = Element::from_name(name.as_ref())
                    .ok_or_else(|| state.error_at(offset, format!("</{}> closes no element", echo(name.as_ref()))))?;
                state.close(element, offset)?;
            }
            Event::Text(t) => state.text(&t, offset)?,
            Event::CData(_) | Event::GeneralRef(_) => {
                return Err(state.error_at(
                    offset,
                    "a CDATA section or an entity reference: a SARSOP policy holds plain numbers",
                ));
            }
            Event::Comment(_) | Event::PI(_) | Event::Decl(_) | Event::DocType(_) => {
                if let Some(&(element @ (Element::Vector | Element::Entry), _)) = state.open.last() {
                    return Err(state.error_at(
                        offset,
                        format!("markup inside <{}>: a vector holds numbers only", element.name()),
                    ));
                }
            }
            Event::Eof => return state.finish(),
        }
    }
}

/// The elements of a SARSOP policy file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Element {
    Policy,
    AlphaVector,
    Vector,
    SparseVector,
    Entry,
}

impl Element {
    const ALL: [Self; 5] = [
        Self::Policy,
        Self::AlphaVector,
        Self::Vector,
        Self::SparseVector,
        Self::Entry,
    ];

    fn name(self) -> &'static str {
        match self {
            Self::Policy => "Policy",
            Self::AlphaVector => "AlphaVector",
            Self::Vector => "Vector",
            Self::SparseVector => "SparseVector",
            Self::Entry => "Entry",
        }
    }

    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|e| e.name() == name)
    }

    /// The element it stands in (`None`: the document's root).
    fn parent(self) -> Option<Self> {
        match self {
            Self::Policy => None,
            Self::AlphaVector => Some(Self::Policy),
            Self::Vector | Self::SparseVector => Some(Self::AlphaVector),
            Self::Entry => Some(Self::SparseVector),
        }
    }
}

/// A vector being read: its action, where it starts, and its entries so
/// far (in order for a `<Vector>`, as `(index, value)` for a
/// `<SparseVector>`).
struct VectorInProgress {
    action: usize,
    pos: SourcePos,
    dense: Vec<f64>,
    sparse: Vec<(usize, f64, SourcePos)>,
}

/// What `<AlphaVector>` declares, and where.
struct Declared {
    width: usize,
    count: Option<usize>,
    pos: SourcePos,
}

/// The state of [`parse_sarsop_policy`]: the open elements, what the file
/// has declared, and the vectors read so far.
struct SarsopReader<'t> {
    text: &'t str,
    file: &'t str,
    open: Vec<(Element, SourcePos)>,
    seen_policy: bool,
    policy_closed: bool,
    solver: Option<String>,
    bound: BoundKind,
    /// The model fingerprint of `<Policy>`'s attributes, and where it is.
    model: Option<ModelFingerprint>,
    policy_pos: Option<SourcePos>,
    declared: Option<Declared>,
    vectors: Vec<(usize, Vec<f64>)>,
    current: Option<VectorInProgress>,
    /// The words of the `<Entry>` being read, with their positions.
    entry: Vec<(String, SourcePos)>,
    /// The entries the sparse vectors so far fill, listed or not.
    expanded: usize,
}

impl<'t> SarsopReader<'t> {
    fn new(text: &'t str, file: &'t str) -> Self {
        Self {
            text,
            file,
            open: Vec::new(),
            seen_policy: false,
            policy_closed: false,
            solver: None,
            bound: BoundKind::Unknown,
            model: None,
            policy_pos: None,
            declared: None,
            vectors: Vec::new(),
            current: None,
            entry: Vec::new(),
            expanded: 0,
        }
    }

    fn pos(&self, offset: usize) -> SourcePos {
        SourcePos::at_offset(self.file, self.text, offset)
    }

    fn error_at(&self, offset: usize, message: impl Into<String>) -> Error {
        Error::PolicyFile {
            pos: self.pos(offset),
            message: message.into(),
        }
    }

    /// Opens an element: it must be one of the format's, in its place.
    fn open(&mut self, e: &BytesStart<'_>, offset: usize) -> Result<Element> {
        let pos = self.pos(offset);
        let fail = |message: String| Error::PolicyFile {
            pos: pos.clone(),
            message,
        };
        let name = e.name();
        let Some(element) = Element::from_name(name.as_ref()) else {
            return Err(fail(format!(
                "<{}> is not an element of a SARSOP policy (Policy, AlphaVector, Vector, SparseVector, Entry)",
                echo(name.as_ref())
            )));
        };
        if self.policy_closed {
            return Err(fail(format!("<{}> after </Policy>", element.name())));
        }
        let inside = self.open.last().map(|(e, p)| (*e, p.line));
        if inside.map(|(e, _)| e) != element.parent() {
            let place = match element.parent() {
                Some(parent) => format!("it belongs directly in <{}>", parent.name()),
                None => "it must be the outermost element".to_string(),
            };
            return Err(fail(match inside {
                Some((outer, line)) => format!(
                    "<{}> inside <{}> (opened on line {line}): {place}",
                    element.name(),
                    outer.name()
                ),
                None => format!("<{}> outside any element: {place}", element.name()),
            }));
        }
        let attributes = Attributes::of(e, &pos)?;
        match element {
            Element::Policy => {
                if self.seen_policy {
                    return Err(fail("a second <Policy>: a file holds one".into()));
                }
                self.seen_policy = true;
                self.solver = attributes.get("solver").map(str::to_string);
                self.model = attributes.fingerprint()?;
                self.policy_pos = Some(pos.clone());
                if let Some(word) = attributes.get("bound") {
                    self.bound = word
                        .parse()
                        .map_err(|_| fail(format!("bound=\"{}\" is not lower, upper, none or unknown", echo(word))))?;
                }
            }
            Element::AlphaVector => {
                if self.declared.is_some() {
                    return Err(fail("a second <AlphaVector>: a policy holds one".into()));
                }
                let width = attributes
                    .count("vectorLength")?
                    .ok_or_else(|| fail("<AlphaVector> needs vectorLength, the vectors' number of entries".into()))?;
                if width == 0 {
                    return Err(fail("vectorLength=\"0\": a vector has at least one entry".into()));
                }
                attributes.only_value(
                    "numObsValue",
                    1,
                    "vectors per value of an observed state variable (a factored model) are not supported; a flat model's policy has 1",
                )?;
                self.declared = Some(Declared {
                    width,
                    count: attributes.count("numVectors")?,
                    pos: pos.clone(),
                });
            }
            Element::Vector | Element::SparseVector => {
                let action = attributes
                    .count("action")?
                    .ok_or_else(|| fail(format!("<{}> needs an action", element.name())))?;
                attributes.only_value("obsValue", 0, "a flat model's vectors have obsValue 0 (numObsValue 1)")?;
                self.current = Some(VectorInProgress {
                    action,
                    pos: pos.clone(),
                    dense: Vec::new(),
                    sparse: Vec::new(),
                });
            }
            Element::Entry => self.entry.clear(),
        }
        self.open.push((element, pos));
        Ok(element)
    }

    /// Closes the innermost element, which must be `element`, and checks
    /// what it holds.
    fn close(&mut self, element: Element, offset: usize) -> Result<()> {
        match self.open.pop() {
            Some((open, _)) if open == element => {}
            Some((open, at)) => {
                return Err(self.error_at(
                    offset,
                    format!("</{}> closes <{}> of line {}", element.name(), open.name(), at.line),
                ));
            }
            None => return Err(self.error_at(offset, format!("</{}> closes no element", element.name()))),
        }
        let width = self.declared.as_ref().map_or(0, |d| d.width);
        match element {
            Element::Policy => self.policy_closed = true,
            Element::AlphaVector => {
                if let Some(d) = &self.declared
                    && let Some(n) = d.count
                    && n != self.vectors.len()
                {
                    return Err(Error::PolicyFile {
                        pos: d.pos.clone(),
                        message: format!("numVectors says {n}, the <AlphaVector> holds {}", self.vectors.len()),
                    });
                }
            }
            Element::Vector => {
                let Some(v) = self.current.take() else {
                    return Err(self.error_at(offset, "</Vector> without its vector"));
                };
                if v.dense.len() != width {
                    return Err(Error::PolicyFile {
                        pos: v.pos,
                        message: format!("vector has {} entries, vectorLength says {width}", v.dense.len()),
                    });
                }
                self.vectors.push((v.action, v.dense));
            }
            Element::SparseVector => {
                let Some(v) = self.current.take() else {
                    return Err(self.error_at(offset, "</SparseVector> without its vector"));
                };
                // A sparse vector costs its vectorLength entries in memory,
                // however few the file lists: a bound on their total keeps
                // a small file from claiming gigabytes.
                self.expanded = self.expanded.saturating_add(width);
                if self.expanded > SPARSE_ENTRY_LIMIT {
                    return Err(Error::PolicyFile {
                        pos: v.pos,
                        message: format!(
                            "the sparse vectors so far fill {} entries, more than the {SPARSE_ENTRY_LIMIT} a file may expand to",
                            self.expanded
                        ),
                    });
                }
                let mut entries = v.sparse;
                entries.sort_by_key(|e| e.0);
                let mut dense = Vec::new();
                if dense.try_reserve_exact(width).is_err() {
                    return Err(Error::PolicyFile {
                        pos: v.pos,
                        message: format!("a sparse vector of vectorLength {width} does not fit in memory"),
                    });
                }
                dense.resize(width, 0.0);
                let mut last: Option<usize> = None;
                for (index, value, pos) in entries {
                    let fail = |message: String| Err(Error::PolicyFile { pos, message });
                    if last == Some(index) {
                        return fail(format!("entry {index} is given twice"));
                    }
                    let Some(slot) = dense.get_mut(index) else {
                        return fail(format!("entry index {index} is not below vectorLength {width}"));
                    };
                    *slot = value;
                    last = Some(index);
                }
                self.vectors.push((v.action, dense));
            }
            Element::Entry => {
                let words = std::mem::take(&mut self.entry);
                let entry_pos = self.pos(offset);
                let [(index, index_pos), (value, value_pos)] =
                    <[_; 2]>::try_from(words).map_err(|words| Error::PolicyFile {
                        pos: words.first().map_or(entry_pos, |w| w.1.clone()),
                        message: format!(
                            "<Entry> holds {}, expected an index and a value",
                            count(words.len(), "word", "words")
                        ),
                    })?;
                let index = index.parse::<usize>().map_err(|_| Error::PolicyFile {
                    pos: index_pos.clone(),
                    message: format!("entry index `{}` is not a non-negative integer", echo(&index)),
                })?;
                let value = finite_number(&value).ok_or_else(|| Error::PolicyFile {
                    pos: value_pos,
                    message: format!("`{}` is not a finite number", echo(&value)),
                })?;
                if let Some(v) = self.current.as_mut() {
                    v.sparse.push((index, value, index_pos));
                }
            }
        }
        Ok(())
    }

    /// Text: the numbers of a vector or an entry, or white space between
    /// elements.
    fn text(&mut self, t: &str, offset: usize) -> Result<()> {
        let inside = self.open.last().map(|(e, _)| *e);
        for (at, word) in words_with_offsets(t) {
            let word_offset = offset.saturating_add(at);
            match inside {
                Some(Element::Vector) => {
                    let x = finite_number(word).ok_or_else(|| {
                        self.error_at(word_offset, format!("`{}` is not a finite number", echo(word)))
                    })?;
                    if let Some(v) = self.current.as_mut() {
                        v.dense.push(x);
                    }
                }
                Some(Element::Entry) => {
                    let pos = self.pos(word_offset);
                    self.entry.push((word.to_string(), pos));
                }
                Some(element) => {
                    return Err(self.error_at(
                        word_offset,
                        format!(
                            "text `{}` in <{}>: numbers belong in a vector",
                            echo(word),
                            element.name()
                        ),
                    ));
                }
                None => {
                    return Err(self.error_at(word_offset, format!("text `{}` outside <Policy>", echo(word))));
                }
            }
        }
        Ok(())
    }

    /// The end of the file: every element closed, the policy whole.
    fn finish(self) -> Result<AlphaVectorPolicy> {
        if let Some((element, pos)) = self.open.last() {
            return Err(self.error_at(
                self.text.len(),
                format!(
                    "the file ends inside <{}> (opened on line {}): it is cut short",
                    element.name(),
                    pos.line
                ),
            ));
        }
        if !self.seen_policy {
            return Err(file_error(self.file, 1, 1, "not a SARSOP policy: no <Policy> element"));
        }
        let Some(declared) = self.declared else {
            return Err(file_error(self.file, 1, 1, "no <AlphaVector> element"));
        };
        if self.vectors.is_empty() {
            return Err(Error::PolicyFile {
                pos: declared.pos,
                message: "the <AlphaVector> holds no vector".into(),
            });
        }
        let alphas = AlphaSet::from_vectors(declared.width, self.vectors)?;
        if let Some(misfit) = self.model.as_ref().and_then(|m| m.misfit(&alphas)) {
            return Err(Error::PolicyFile {
                pos: self.policy_pos.unwrap_or_else(|| SourcePos::new(self.file, 1, 1)),
                message: misfit,
            });
        }
        Ok(AlphaVectorPolicy {
            model: self.model,
            ..AlphaVectorPolicy::new(
                self.solver.unwrap_or_else(|| UNNAMED_SOLVER.to_string()),
                self.bound,
                alphas,
            )
        })
    }
}

/// The attributes of an element, their values unescaped, and where the
/// element starts.
struct Attributes {
    values: Vec<(String, String)>,
    pos: SourcePos,
}

impl Attributes {
    /// All of `e`'s attributes; a malformed or repeated one is an error at
    /// the element.
    fn of(e: &BytesStart<'_>, pos: &SourcePos) -> Result<Self> {
        let fail = |message: String| Error::PolicyFile {
            pos: pos.clone(),
            message,
        };
        let mut values = Vec::new();
        for a in e.attributes() {
            let a = a.map_err(|err| fail(format!("malformed attribute: {err}")))?;
            let value = a
                .normalized_value(quick_xml::XmlVersion::Implicit1_0)
                .map_err(|err| fail(format!("attribute {}: {err}", echo(a.key.as_ref()))))?;
            values.push((a.key.as_ref().to_string(), value.into_owned()));
        }
        Ok(Self {
            values,
            pos: pos.clone(),
        })
    }

    fn get(&self, name: &str) -> Option<&str> {
        self.values.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    /// A non-negative integer attribute, if present; an error at the
    /// element if it is something else.
    fn count(&self, name: &str) -> Result<Option<usize>> {
        self.get(name)
            .map(|v| {
                v.trim().parse::<usize>().map_err(|_| Error::PolicyFile {
                    pos: self.pos.clone(),
                    message: format!("{name}=\"{}\" is not a non-negative integer", echo(v)),
                })
            })
            .transpose()
    }

    /// The model fingerprint of `<Policy>`'s five attributes
    /// ([`FINGERPRINT_ATTRIBUTES`]): all of them, or none (`None`).
    fn fingerprint(&self) -> Result<Option<ModelFingerprint>> {
        let [states, actions, observations, names, numbers] = FINGERPRINT_ATTRIBUTES;
        if FINGERPRINT_ATTRIBUTES.iter().all(|n| self.get(n).is_none()) {
            return Ok(None);
        }
        let fail = |message: String| Error::PolicyFile {
            pos: self.pos.clone(),
            message,
        };
        let missing = |name: &str| {
            fail(format!(
                "{name} is missing: a model fingerprint is the five attributes {} together",
                FINGERPRINT_ATTRIBUTES.join(", ")
            ))
        };
        let count = |name: &str| self.count(name)?.ok_or_else(|| missing(name));
        let hash = |name: &str| {
            let text = self.get(name).ok_or_else(|| missing(name))?;
            hex_hash::parse(text).map_err(|e| fail(format!("{name}: {e}")))
        };
        Ok(Some(ModelFingerprint {
            states: count(states)?,
            actions: count(actions)?,
            observations: count(observations)?,
            names: hash(names)?,
            numbers: hash(numbers)?,
        }))
    }

    /// Checks that a count attribute, where present, is `only`; `why`
    /// says why another value is refused.
    fn only_value(&self, name: &str, only: usize, why: &str) -> Result<()> {
        match self.count(name)? {
            Some(n) if n != only => Err(Error::PolicyFile {
                pos: self.pos.clone(),
                message: format!("{name}=\"{n}\": {why}"),
            }),
            _ => Ok(()),
        }
    }
}

/// A finite `f64`, or `None`.
fn finite_number(word: &str) -> Option<f64> {
    word.parse::<f64>().ok().filter(|x| x.is_finite())
}

/// The white-space-separated words of a text, each with its byte offset.
fn words_with_offsets(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut start: Option<usize> = None;
    let mut chars = text.char_indices().chain(std::iter::once((text.len(), ' ')));
    std::iter::from_fn(move || {
        for (at, c) in chars.by_ref() {
            match (c.is_whitespace(), start) {
                (false, None) => start = Some(at),
                (true, Some(from)) => {
                    start = None;
                    return Some((from, &text[from..at]));
                }
                _ => {}
            }
        }
        None
    })
}

/// Writes SARSOP `.policy` XML, with the solver name and the bound kind as
/// the `solver` and `bound` attributes of `<Policy>` (no `bound` for
/// [`BoundKind::Unknown`]), and the model fingerprint where the policy has
/// one as its five `model...` attributes (see the
/// [module documentation](self)); readers of SARSOP's format skip them.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::policy_file::{parse_sarsop_policy, write_sarsop_policy};
/// use pomdp_solvers::{BoundKind, Check, Horizon, Qmdp, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut qmdp, &Termination::default().check()?, &mut [])?.policy;
/// let text = write_sarsop_policy(&policy);
/// assert!(text.contains("solver=\"qmdp\" bound=\"upper\""), "{text}");
/// assert!(text.contains("vectorLength=\"2\" numObsValue=\"1\" numVectors=\"3\""), "{text}");
/// let back = parse_sarsop_policy(&text, "qmdp.policy")?;
/// assert_eq!(back, policy);
/// // QMDP's 189 at b0: listen, then the MDP's -1 + 0.95 * 200.
/// assert!((back.vector_value(&model.start_belief()) - 189.0).abs() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_sarsop_policy(policy: &AlphaVectorPolicy) -> String {
    let mut out = Vec::new();
    // Writing into memory cannot fail, and the text is ASCII.
    let _ = write_sarsop_policy_to(policy, &mut out);
    String::from_utf8(out).unwrap_or_default()
}

/// [`write_sarsop_policy`] into `w` as it goes, never holding the text
/// whole.
pub fn write_sarsop_policy_to(policy: &AlphaVectorPolicy, w: &mut dyn std::io::Write) -> std::io::Result<()> {
    w.write_all(b"<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n")?;
    write!(
        w,
        "<Policy version=\"0.1\" type=\"value\" model=\"pomdp-toolkit\" solver=\"{}\"",
        xml_attribute(&policy.solver)
    )?;
    if policy.bound != BoundKind::Unknown {
        write!(w, " bound=\"{}\"", policy.bound.name())?;
    }
    if let Some(m) = &policy.model {
        let values = [
            m.states.to_string(),
            m.actions.to_string(),
            m.observations.to_string(),
            hex_hash::format(m.names),
            hex_hash::format(m.numbers),
        ];
        for (name, value) in FINGERPRINT_ATTRIBUTES.iter().zip(values) {
            write!(w, " {name}=\"{value}\"")?;
        }
    }
    w.write_all(b">\n")?;
    writeln!(
        w,
        "<AlphaVector vectorLength=\"{}\" numObsValue=\"1\" numVectors=\"{}\">",
        policy.alphas.num_states(),
        policy.alphas.len()
    )?;
    for (a, v) in policy.alphas.iter() {
        write!(w, "<Vector action=\"{a}\" obsValue=\"0\">")?;
        write_numbers(w, &v)?;
        w.write_all(b" </Vector>\n")?;
    }
    w.write_all(b"</AlphaVector> </Policy>\n")
}

/// Reads a native `.ron` policy, solver name and bound kind included;
/// `file` names it in error positions.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_core::Policy;
/// use pomdp_solvers::policy_file::{parse_ron_policy, write_ron_policy};
/// use pomdp_solvers::{Blind, BoundKind, Check, Horizon, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let mut blind = Blind::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut blind, &Termination::default().check()?, &mut [])?.policy;
/// let back = parse_ron_policy(&write_ron_policy(&policy)?, "blind.ron")?;
/// assert_eq!((back.solver.as_str(), back.bound), ("blind", BoundKind::Lower));
/// assert_eq!(back.value(&model.start_belief()), policy.value(&model.start_belief()));
/// // A malformed file is an error at its position.
/// let error = parse_ron_policy("(solver: 1)", "bad.ron").unwrap_err();
/// assert!(error.to_string().starts_with("bad.ron:1:"), "{error}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn parse_ron_policy(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    ron::from_str(text).map_err(|e| Error::PolicyFile {
        pos: SourcePos::of_ron(file, &e),
        message: e.code.to_string(),
    })
}

/// Writes a native `.ron` policy.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::policy_file::{parse_ron_policy, write_ron_policy};
/// use pomdp_solvers::{Check, Fib, Horizon, Termination, solve};
///
/// let model = TigerParams::default().build()?;
/// let mut fib = Fib::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut fib, &Termination::default().check()?, &mut [])?.policy;
/// let text = write_ron_policy(&policy)?;
/// assert!(text.contains("solver: \"fib\"") && text.contains("bound: Upper"), "{text}");
/// // Every entry reads back to the same `f64`.
/// let back = parse_ron_policy(&text, "fib.ron")?;
/// assert_eq!(back, policy);
/// // FIB's upper bound at b0, 8.5 / 0.0975, above Tiger's optimum of 19.3714.
/// assert!((back.vector_value(&model.start_belief()) - 8.5 / 0.0975).abs() < 1e-3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_ron_policy(policy: &AlphaVectorPolicy) -> Result<String> {
    ron::ser::to_string_pretty(policy, ron_config()).map_err(|e| file_error("<ron>", 1, 1, e.to_string()))
}

/// The layout of `.ron` policies: one line per vector.
fn ron_config() -> ron::ser::PrettyConfig {
    ron::ser::PrettyConfig::new().depth_limit(2)
}

/// Reads a policy file, choosing the format by extension. A file that does
/// not record what its vectors bound (any `.alpha` file, a `.policy` file
/// of SARSOP's) reads as [`BoundKind::Unknown`]; see the
/// [module documentation](self) and [`AlphaVectorPolicy::assuming`].
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{
///     AlphaVectorPolicy, BoundKind, Check, Error, Horizon, Qmdp, Termination, read_policy, solve, write_policy,
/// };
///
/// let model = TigerParams::default().build()?;
/// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut qmdp, &Termination::default().check()?, &mut [])?.policy;
/// let path = std::env::temp_dir().join(format!("read-policy-{}.alpha", std::process::id()));
/// write_policy(&policy, &path)?;
/// let back = read_policy(&path);
/// std::fs::remove_file(&path)?;
/// // An `.alpha` file keeps the vectors, not what they bound.
/// let back = back?;
/// assert_eq!((back.solver.as_str(), back.bound), ("file", BoundKind::Unknown));
/// assert_eq!(back.alphas, policy.alphas);
/// assert_eq!(back.assuming(BoundKind::Upper)?, AlphaVectorPolicy { solver: "file".into(), ..policy });
/// // A file that is not there is an error that names it.
/// assert!(matches!(read_policy(&path), Err(Error::Io { path: p, .. }) if p == path));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_policy(path: impl AsRef<Path>) -> Result<AlphaVectorPolicy> {
    let path = path.as_ref();
    let format = PolicyFormat::from_path(path)?;
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let name = path.display().to_string();
    match format {
        PolicyFormat::Alpha => parse_alpha(&text, &name),
        PolicyFormat::Sarsop => parse_sarsop_policy(&text, &name),
        PolicyFormat::Ron => parse_ron_policy(&text, &name),
    }
}

/// A policy read for a model, with the warnings met on the way (see
/// [`read_policy_for`]).
#[derive(Debug, Clone)]
pub struct LoadedPolicy {
    /// The policy, checked against the model.
    pub policy: AlphaVectorPolicy,
    /// What could not be checked, for the caller to show: a file without a
    /// model fingerprint was checked on its sizes only.
    pub warnings: Vec<Warning>,
}

/// Reads a policy file ([`read_policy`]) for `model`: an error if the file
/// records another model ([`Error::OtherModel`], naming what differs:
/// sizes, names or numbers) or its vectors do not fit the model
/// ([`Error::PolicyMismatch`]); a warning, returned with the policy, if it
/// records no model fingerprint (an `.alpha` file, a SARSOP `.policy` file
/// or one written before the fingerprint), which then was checked on its
/// sizes only.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::fingerprint::ModelDifference;
/// use pomdp_solvers::{Check, Error, SolverConfig, SolverKind, Termination, read_policy_for, solve, write_policy};
///
/// let tiger = TigerParams::default().build()?;
/// let mut qmdp = SolverConfig::default_for(SolverKind::Qmdp)?.build(&tiger, None)?;
/// let policy = solve(qmdp.as_mut(), &Termination::default().check()?, &mut [])?.policy;
/// let dir = tempfile::tempdir()?;
/// for extension in ["ron", "policy", "alpha"] {
///     let path = dir.path().join(format!("tiger.{extension}"));
///     write_policy(&policy, &path)?;
///     let loaded = read_policy_for(&path, &tiger)?;
///     assert_eq!(loaded.policy.alphas, policy.alphas);
///     // Only `.alpha` has no room for the fingerprint: a warning says so.
///     assert_eq!(loaded.warnings.len(), usize::from(extension == "alpha"));
///     // The same file is refused for a Tiger with another listening accuracy.
///     let keen = TigerParams { listen_accuracy: 0.9, ..TigerParams::default() }.build()?;
///     let read = read_policy_for(&path, &keen);
///     if extension != "alpha" {
///         assert!(matches!(read, Err(Error::OtherModel { differs: ModelDifference::Numbers, .. })));
///     }
/// }
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn read_policy_for(path: impl AsRef<Path>, model: &Pomdp) -> Result<LoadedPolicy> {
    let path = path.as_ref();
    let policy = read_policy(path)?;
    let warnings = policy.check_model(model, &path.display().to_string())?;
    Ok(LoadedPolicy { policy, warnings })
}

/// Writes a policy file, choosing the format by extension. `.ron` and
/// `.policy` keep the solver name, the bound kind and the model
/// fingerprint, `.alpha` the vectors only (see the
/// [module documentation](self)).
///
/// The write is atomic: the text goes to a temporary file in the same
/// folder, which is then renamed over `path`. A write that fails (a full
/// disk, a folder that is not there) is an [`Error::Io`] naming `path`,
/// and leaves neither a partial file nor a change to what `path` held.
///
/// # Examples
///
/// ```
/// use pomdp_classic::tiger::TigerParams;
/// use pomdp_solvers::{Check, Error, Horizon, Qmdp, Termination, read_policy, solve, write_policy};
///
/// let model = TigerParams::default().build()?;
/// let mut qmdp = Qmdp::new(&model, model.start_belief(), Horizon::Infinite, 1e-3)?;
/// let policy = solve(&mut qmdp, &Termination::default().check()?, &mut [])?.policy;
/// // `.ron` and `.policy` files read back as the same policy.
/// for extension in ["ron", "policy"] {
///     let path = std::env::temp_dir().join(format!("write-policy-{}.{extension}", std::process::id()));
///     write_policy(&policy, &path)?;
///     let back = read_policy(&path);
///     std::fs::remove_file(&path)?;
///     assert_eq!(back?, policy);
/// }
/// // An extension that names no policy format is an error, before any file is written.
/// let path = std::env::temp_dir().join(format!("write-policy-{}.txt", std::process::id()));
/// assert!(matches!(write_policy(&policy, &path), Err(Error::UnsupportedExtension(_))));
/// assert!(!path.exists());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn write_policy(policy: &AlphaVectorPolicy, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let format = PolicyFormat::from_path(path)?;
    // The text goes to the file as it is made: a policy of thousands of
    // vectors over tens of thousands of states is hundreds of MB of text.
    pomdp_core::write_atomically_with(path, |w| match format {
        PolicyFormat::Alpha => write_alpha_to(policy, w),
        PolicyFormat::Sarsop => write_sarsop_policy_to(policy, w),
        PolicyFormat::Ron => ron::Options::default()
            .to_io_writer_pretty(w, policy, ron_config())
            .map_err(|e| std::io::Error::other(e.to_string())),
    })
    .map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn policy() -> AlphaVectorPolicy {
        AlphaVectorPolicy::new(
            "pbvi",
            BoundKind::Lower,
            AlphaSet::from_vectors(
                3,
                vec![(0, vec![-81.5975, 3.01448, 1e-7]), (2, vec![0.1, -2.5e10, 19.3714])],
            )
            .unwrap(),
        )
    }

    #[test]
    fn alpha_round_trip() {
        let p = policy();
        let back = parse_alpha(&write_alpha(&p), "p.alpha").unwrap();
        assert_eq!(back.alphas, p.alphas);
    }

    #[test]
    fn alpha_text_is_numbers_only_and_reads_as_unknown() {
        let text = write_alpha(&policy());
        assert_eq!(text, "0\n-81.5975 3.01448 1e-7\n\n2\n0.1 -25000000000.0 19.3714\n\n");
        let back = parse_alpha(&text, "p.alpha").unwrap();
        assert_eq!((back.solver.as_str(), back.bound), ("file", BoundKind::Unknown));
    }

    #[test]
    fn sarsop_round_trip_and_hand_written_file() {
        for bound in BoundKind::ALL {
            let p = AlphaVectorPolicy { bound, ..policy() };
            let text = write_sarsop_policy(&p);
            assert_eq!(text.contains("bound="), bound != BoundKind::Unknown, "{text}");
            assert_eq!(parse_sarsop_policy(&text, "p.policy").unwrap(), p);
        }
        let text = "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n\
            <Policy version=\"0.1\" type=\"value\" model=\"tiger.pomdp\" >\n\
            <AlphaVector vectorLength=\"2\" numObsValue=\"1\" numVectors=\"2\">\n\
            <Vector action=\"0\" obsValue=\"0\">-81.5975 3.01448 </Vector>\n\
            <Vector action=\"1\" obsValue=\"0\">3.01448 -81.5975 </Vector>\n\
            </AlphaVector> </Policy>\n";
        let p = parse_sarsop_policy(text, "t.policy").unwrap();
        assert_eq!((p.solver.as_str(), p.bound), ("file", BoundKind::Unknown));
        assert_eq!(p.alphas.len(), 2);
        assert_eq!(p.alphas.action(1), 1);
        assert_eq!(&*p.alphas.vector(0), &[-81.5975, 3.01448]);
    }

    #[test]
    fn solver_names_survive_xml_escaping() {
        let name = "a<b> & \"c\" 'd'\té\n";
        let p = AlphaVectorPolicy::new(name, BoundKind::Upper, policy().alphas);
        let text = write_sarsop_policy(&p);
        assert!(text.is_ascii(), "{text}");
        assert!(
            text.contains("solver=\"a&lt;b&gt; &amp; &quot;c&quot; 'd'&#9;&#233;&#10;\""),
            "{text}"
        );
        assert_eq!(parse_sarsop_policy(&text, "p.policy").unwrap().solver, name);
    }

    #[test]
    fn an_unknown_bound_word_is_an_error_at_the_policy_element() {
        let text = "<?xml version=\"1.0\"?>\n<Policy bound=\"sideways\">\n<AlphaVector vectorLength=\"1\">\n\
            <Vector action=\"0\">1</Vector></AlphaVector></Policy>";
        let e = parse_sarsop_policy(text, "p.policy").unwrap_err();
        assert!(e.to_string().starts_with("p.policy:2:1: bound=\"sideways\""), "{e}");
    }

    #[test]
    fn ron_round_trip_keeps_the_bound_kind() {
        let p = AlphaVectorPolicy {
            bound: BoundKind::Upper,
            ..policy()
        };
        let back = parse_ron_policy(&write_ron_policy(&p).unwrap(), "p.ron").unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn malformed_files_give_positions() {
        let e = parse_alpha("0\n1.0 2.0\n\n1\n1.0 x\n", "p.alpha").unwrap_err();
        assert!(
            matches!(&e, Error::PolicyFile { pos, .. } if (pos.line, pos.column) == (5, 5)),
            "{e}"
        );
        let e = parse_alpha("0\n1.0 2.0\n1\n1.0\n", "p.alpha").unwrap_err();
        assert!(e.to_string().contains("earlier vectors have 2"), "{e}");
        let e = parse_alpha("0\n", "p.alpha").unwrap_err();
        assert!(e.to_string().contains("no vector"), "{e}");
        let e = parse_sarsop_policy(
            "<Policy><AlphaVector vectorLength=\"2\" numVectors=\"1\">\n<Vector action=\"0\">1 2 3</Vector></AlphaVector></Policy>",
            "p.policy",
        )
        .unwrap_err();
        assert!(matches!(&e, Error::PolicyFile { pos, .. } if pos.line == 2), "{e}");
        let e = parse_sarsop_policy(
            "<Policy><AlphaVector vectorLength=\"2\">\n<Vector>1 2</Vector>",
            "p.policy",
        )
        .unwrap_err();
        assert!(e.to_string().contains("action"), "{e}");
        assert!(parse_sarsop_policy("<Policy></Vector>", "p.policy").is_err());
        // Offsets inside a multi-byte character do not panic.
        assert!(parse_sarsop_policy("<Policy>é<Vector action=\"é\">", "p.policy").is_err());
        // A character that XML allows nowhere is refused where it is: kept
        // in the solver's name, it could not be written back (found by the
        // fuzz target `policy_readers`).
        let vectors =
            "<AlphaVector vectorLength=\"2\" numVectors=\"1\"><Vector action=\"0\">1 2</Vector></AlphaVector></Policy>";
        for (solver, column) in [("bl\u{0}ind", 19), ("b\u{FFFE}", 18)] {
            let e = parse_sarsop_policy(&format!("<Policy solver=\"{solver}\">{vectors}"), "p.policy").unwrap_err();
            assert!(
                matches!(&e, Error::PolicyFile { pos, message }
                    if (pos.line, pos.column) == (1, column) && message.ends_with("is not allowed in XML")),
                "{e}"
            );
        }
        let clean = parse_sarsop_policy(&format!("<Policy solver=\"blind\">{vectors}"), "p.policy").unwrap();
        assert_eq!(clean.solver, "blind");
    }
}
