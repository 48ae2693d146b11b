//! Where a command's model comes from: a file, or a generator in code.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pomdp_core::{Pomdp, Warning, load_model};

/// A model named on the command line: a `.pomdp`/`.POMDP`/`.ron` path, or
/// `gen:NAME` for a model generated in code.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSource {
    File(PathBuf),
    Generated(String),
}

/// The generated models `gen:NAME` can name.
pub const GENERATED: &[(&str, &str)] = &[("tiger", "Tiger (Kaelbling, Littman, Cassandra 1998), discount 0.95")];

impl ModelSource {
    pub fn parse(spec: &str) -> Self {
        match spec.strip_prefix("gen:") {
            Some(name) => Self::Generated(name.to_string()),
            None => Self::File(PathBuf::from(spec)),
        }
    }

    /// A label for reports.
    pub fn label(&self) -> String {
        match self {
            Self::File(p) => p.display().to_string(),
            Self::Generated(n) => format!("gen:{n}"),
        }
    }
}

/// A loaded model with the reader's warnings.
pub struct Loaded {
    pub model: Pomdp,
    pub warnings: Vec<Warning>,
    pub label: String,
}

pub fn load(spec: &str) -> Result<Loaded> {
    let source = ModelSource::parse(spec);
    let label = source.label();
    let (model, warnings) = match &source {
        ModelSource::File(path) => {
            let parsed = load_model(path).with_context(|| format!("cannot load model {}", path.display()))?;
            (parsed.model, parsed.warnings)
        }
        ModelSource::Generated(name) => (generate(name)?, Vec::new()),
    };
    Ok(Loaded { model, warnings, label })
}

fn generate(name: &str) -> Result<Pomdp> {
    match name {
        "tiger" => Ok(pomdp_classic::tiger::TigerParams::default().build()?),
        _ => {
            let known: Vec<String> = GENERATED.iter().map(|(n, d)| format!("  gen:{n}  {d}")).collect();
            bail!("unknown generated model `gen:{name}`; known:\n{}", known.join("\n"))
        }
    }
}

/// Prints the reader's warnings to standard error.
pub fn print_warnings(warnings: &[Warning]) {
    for w in warnings {
        eprintln!("{w}");
    }
}

/// Whether a path names a file format we write.
pub fn check_output_path(path: &Path) -> Result<()> {
    pomdp_core::ModelFormat::from_path(path)?;
    Ok(())
}
