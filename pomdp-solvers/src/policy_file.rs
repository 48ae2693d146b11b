//! Policy files, chosen by extension:
//!
//! - `.alpha`, pomdp-solve's format: for each vector, a line with the
//!   action index, then a line with the vector, then a blank line;
//! - `.policy`, SARSOP's XML format:
//!   `<Policy version="0.1" type="value">`, one
//!   `<AlphaVector vectorLength=.. numObsValue="1" numVectors=..>`, and a
//!   `<Vector action=.. obsValue="0">v1 v2 ...</Vector>` per vector;
//! - `.ron`, the native form, which also keeps the solver name and what the
//!   vectors bound.
//!
//! Vectors read from `.alpha` and `.policy` files are taken as lower bounds,
//! which is what pomdp-solve and SARSOP write.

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
/// Lines starting with `#` are skipped. The vectors are taken as a lower
/// bound, from a solver named `file`.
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
        "file",
        BoundKind::Lower,
        AlphaSet::from_vectors(width, vectors)?,
    ))
}

/// Writes pomdp-solve `.alpha` text, each entry printed so that it reads
/// back to the same `f64`.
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

/// Reads SARSOP `.policy` XML; `file` names it in error positions. The
/// vectors are taken as a lower bound, from a solver named `file`, and
/// their count must match `numVectors` where the file gives it.
pub fn parse_sarsop_policy(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    let mut reader = quick_xml::Reader::from_str(text);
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
                "Policy" => saw_policy = true,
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
        "file",
        BoundKind::Lower,
        AlphaSet::from_vectors(width, vectors)?,
    ))
}

/// Writes SARSOP `.policy` XML.
pub fn write_sarsop_policy(policy: &AlphaVectorPolicy) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n");
    let _ = writeln!(out, "<Policy version=\"0.1\" type=\"value\" model=\"pomdp-toolkit\">");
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
pub fn parse_ron_policy(text: &str, file: &str) -> Result<AlphaVectorPolicy> {
    ron::from_str(text).map_err(|e| Error::PolicyFile {
        pos: SourcePos::of_ron(file, &e),
        message: e.code.to_string(),
    })
}

/// Writes a native `.ron` policy.
pub fn write_ron_policy(policy: &AlphaVectorPolicy) -> Result<String> {
    ron::ser::to_string_pretty(policy, ron::ser::PrettyConfig::new().depth_limit(2))
        .map_err(|e| file_error("<ron>", 1, 1, e.to_string()))
}

/// Reads a policy file, choosing the format by extension.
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

/// Writes a policy file, choosing the format by extension.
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
    fn sarsop_round_trip_and_hand_written_file() {
        let p = policy();
        let back = parse_sarsop_policy(&write_sarsop_policy(&p), "p.policy").unwrap();
        assert_eq!(back.alphas, p.alphas);
        let text = "<?xml version=\"1.0\" encoding=\"ISO-8859-1\"?>\n\
            <Policy version=\"0.1\" type=\"value\" model=\"tiger.pomdp\" >\n\
            <AlphaVector vectorLength=\"2\" numObsValue=\"1\" numVectors=\"2\">\n\
            <Vector action=\"0\" obsValue=\"0\">-81.5975 3.01448 </Vector>\n\
            <Vector action=\"1\" obsValue=\"0\">3.01448 -81.5975 </Vector>\n\
            </AlphaVector> </Policy>\n";
        let p = parse_sarsop_policy(text, "t.policy").unwrap();
        assert_eq!(p.alphas.len(), 2);
        assert_eq!(p.alphas.action(1), 1);
        assert_eq!(p.alphas.vector(0), &[-81.5975, 3.01448]);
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
