//! Policy files, chosen by extension:
//!
//! - `.alpha`, pomdp-solve's format: for each vector, a line with the
//!   action index, then a line with the vector, then a blank line;
//! - `.policy`, SARSOP's XML format:
//!   `<Policy version="0.1" type="value">`, one
//!   `<AlphaVector vectorLength=.. numObsValue="1" numVectors=..>`, and a
//!   `<Vector action=.. obsValue="0">v1 v2 ...</Vector>` per vector;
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

use std::fmt::Write as _;
use std::path::Path;

use pomdp_core::SourcePos;
use pomdp_core::format::by_extension;
use quick_xml::events::Event;

use crate::alpha::AlphaSet;
use crate::error::{Error, Result};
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

/// Line and column (1-based) of a byte offset of the reader.
fn position(text: &str, offset: usize) -> (usize, usize) {
    let pos = SourcePos::at_offset("", text, offset);
    (pos.line, pos.column)
}

/// Reads pomdp-solve `.alpha` text; `file` names it in error positions.
/// Lines starting with `#` are skipped. The format does not say what the
/// vectors bound nor who made them: the policy's bound is
/// [`BoundKind::Unknown`] and its solver `file` (see the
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
/// assert_eq!((policy.alphas.action(1), policy.alphas.vector(1)), (1, &[3.01448, -81.5975][..]));
/// // Written back, the text reads as the same policy.
/// assert_eq!(parse_alpha(&write_alpha(&policy), "again.alpha")?, policy);
/// // A bad entry is an error at its line and column.
/// let error = parse_alpha("0\n1.0 x\n", "bad.alpha").unwrap_err();
/// assert!(error.to_string().starts_with("bad.alpha:2:5:"), "{error}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn parse_alpha(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    let mut vectors: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut pending: Option<usize> = None;
    let mut width: Option<usize> = None;
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') {
            continue;
        }
        match pending {
            None => {
                let action = trimmed.parse::<usize>().map_err(|_| {
                    file_error(file, line_no, 1, format!("expected an action index, found `{trimmed}`"))
                })?;
                pending = Some(action);
            }
            Some(action) => {
                let mut v = Vec::new();
                for (k, word) in line.split_whitespace().enumerate() {
                    let col = line.find(word).map_or(1, |c| c + 1);
                    let x = word.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| {
                        file_error(
                            file,
                            line_no,
                            col,
                            format!("entry {} of the vector: `{word}` is not a number", k + 1),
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
        let (line, column) = position(text, text.len());
        return Err(file_error(file, line, column, "the last action index has no vector"));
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
    let mut out = String::new();
    for (a, v) in policy.alphas.iter() {
        let _ = writeln!(out, "{a}");
        let row: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        let _ = writeln!(out, "{}\n", row.join(" "));
    }
    out
}

fn attribute(e: &quick_xml::events::BytesStart<'_>, name: &str) -> Option<String> {
    e.try_get_attribute(name).ok().flatten().and_then(|a| {
        a.normalized_value(quick_xml::XmlVersion::Implicit1_0)
            .ok()
            .map(|v| v.into_owned())
    })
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
/// count of vectors must match `numVectors` where the file gives it. The
/// solver and the bound kind are those of the `solver` and `bound`
/// attributes of `<Policy>` ([`write_sarsop_policy`] writes them); a file
/// without them, as SARSOP writes, gives solver `file` and
/// [`BoundKind::Unknown`] (see the [module documentation](self)).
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
/// # Ok::<(), pomdp_solvers::Error>(())
/// ```
pub fn parse_sarsop_policy(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut solver: Option<String> = None;
    let mut bound = BoundKind::Unknown;
    let mut vectors: Vec<(usize, Vec<f64>)> = Vec::new();
    let mut width: Option<usize> = None;
    let mut declared: Option<usize> = None;
    let mut current: Option<(usize, Vec<f64>, usize)> = None;
    let mut saw_policy = false;
    loop {
        let offset = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| {
            let (line, column) = position(text, reader.error_position() as usize);
            file_error(file, line, column, format!("malformed XML: {e}"))
        })?;
        let (line, column) = position(text, offset);
        match event {
            Event::Start(e) | Event::Empty(e) => match e.name().as_ref() {
                "Policy" => {
                    saw_policy = true;
                    solver = attribute(&e, "solver");
                    if let Some(word) = attribute(&e, "bound") {
                        bound = word.parse().map_err(|_| {
                            file_error(
                                file,
                                line,
                                column,
                                format!("bound=\"{word}\" is not lower, upper, none or unknown"),
                            )
                        })?;
                    }
                }
                "AlphaVector" => {
                    width = attribute(&e, "vectorLength").and_then(|v| v.parse().ok());
                    declared = attribute(&e, "numVectors").and_then(|v| v.parse().ok());
                    if width.is_none() {
                        return Err(file_error(
                            file,
                            line,
                            column,
                            "<AlphaVector> needs a numeric vectorLength",
                        ));
                    }
                }
                "Vector" => {
                    let action = attribute(&e, "action").and_then(|v| v.parse().ok()).ok_or_else(|| {
                        file_error(file, line, column, "<Vector> needs a non-negative integer action")
                    })?;
                    current = Some((action, Vec::new(), line));
                }
                _ => {}
            },
            Event::Text(t) => {
                if let Some((_, v, _)) = current.as_mut() {
                    for word in t.split_whitespace() {
                        let x = word
                            .parse::<f64>()
                            .ok()
                            .filter(|x| x.is_finite())
                            .ok_or_else(|| file_error(file, line, column, format!("`{word}` is not a number")))?;
                        v.push(x);
                    }
                }
            }
            Event::End(e) if e.name().as_ref() == "Vector" => {
                if let Some((a, v, start_line)) = current.take() {
                    if Some(v.len()) != width {
                        return Err(file_error(
                            file,
                            start_line,
                            1,
                            format!(
                                "vector has {} entries, vectorLength says {}",
                                v.len(),
                                width.unwrap_or(0)
                            ),
                        ));
                    }
                    vectors.push((a, v));
                }
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if !saw_policy {
        return Err(file_error(file, 1, 1, "not a SARSOP policy: no <Policy> element"));
    }
    let Some(width) = width else {
        return Err(file_error(file, 1, 1, "no <AlphaVector> element"));
    };
    if let Some(n) = declared
        && n != vectors.len()
    {
        let (line, column) = position(text, text.len());
        return Err(file_error(
            file,
            line,
            column,
            format!("numVectors says {n}, the file has {}", vectors.len()),
        ));
    }
    Ok(AlphaVectorPolicy::new(
        solver.unwrap_or_else(|| UNNAMED_SOLVER.to_string()),
        bound,
        AlphaSet::from_vectors(width, vectors)?,
    ))
}

/// Writes SARSOP `.policy` XML, with the solver name and the bound kind as
/// the `solver` and `bound` attributes of `<Policy>` (no `bound` for
/// [`BoundKind::Unknown`]); readers of SARSOP's format skip them.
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
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n");
    let _ = write!(
        out,
        "<Policy version=\"0.1\" type=\"value\" model=\"pomdp-toolkit\" solver=\"{}\"",
        xml_attribute(&policy.solver)
    );
    if policy.bound != BoundKind::Unknown {
        let _ = write!(out, " bound=\"{}\"", policy.bound.name());
    }
    out.push_str(">\n");
    let _ = writeln!(
        out,
        "<AlphaVector vectorLength=\"{}\" numObsValue=\"1\" numVectors=\"{}\">",
        policy.alphas.num_states(),
        policy.alphas.len()
    );
    for (a, v) in policy.alphas.iter() {
        let row: Vec<String> = v.iter().map(|x| format!("{x:?}")).collect();
        let _ = writeln!(out, "<Vector action=\"{a}\" obsValue=\"0\">{} </Vector>", row.join(" "));
    }
    out.push_str("</AlphaVector> </Policy>\n");
    out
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
    ron::ser::to_string_pretty(policy, ron::ser::PrettyConfig::new().depth_limit(2))
        .map_err(|e| file_error("<ron>", 1, 1, e.to_string()))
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

/// Writes a policy file, choosing the format by extension. `.ron` and
/// `.policy` keep the solver name and the bound kind, `.alpha` the vectors
/// only (see the [module documentation](self)).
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
    let text = match PolicyFormat::from_path(path)? {
        PolicyFormat::Alpha => write_alpha(policy),
        PolicyFormat::Sarsop => write_sarsop_policy(policy),
        PolicyFormat::Ron => write_ron_policy(policy)?,
    };
    std::fs::write(path, text).map_err(|source| Error::Io {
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
        assert_eq!(p.alphas.vector(0), &[-81.5975, 3.01448]);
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
        assert_eq!(position("aé\nb", 2), (1, 2));
        assert!(parse_sarsop_policy("<Policy>é<Vector action=\"é\">", "p.policy").is_err());
    }
}
