//! Where a command's model comes from: a file, or a generator in code.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use pomdp_classic::rocksample::RockSampleKnowledge;
use pomdp_core::{Pomdp, Warning, load_model_with};

/// A model named on the command line: a `.pomdp`/`.POMDP`/`.ron` path, or
/// `gen:NAME` for a model generated in code.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelSource {
    File(PathBuf),
    Generated(String),
}

/// The generated models `gen:NAME` can name.
pub const GENERATED: &[(&str, &str)] = &[
    ("tiger", "Tiger (Kaelbling, Littman, Cassandra 1998), discount 0.95"),
    (
        "tag",
        "Tag (Pineau, Gordon, Thrun 2003), 870 states, the encoding of TagAvoid",
    ),
    (
        "tag-ends",
        "the same, where tagging ends the episode (zero-reward terminal states) as in the original problem and the DESPOT authors' C++ rules",
    ),
    (
        "rocksample-N-K",
        "RockSample[N, K] (Smith, Simmons 2004), e.g. gen:rocksample-7-8: the standard instance's layout and sensor for [4,4], [5,5], [5,7], [7,8] and [11,11] (as the authors' generators write them); a seeded layout and the sensor e^-d for other sizes",
    ),
    (
        "rocksample-N-K-D",
        "RockSample[N, K] with the sensor's half-efficiency distance D, e.g. gen:rocksample-7-8-20",
    ),
    (
        "rocksample-N-K-exp",
        "RockSample[N, K] with the sensor e^-d ([4,4]'s) whatever the size",
    ),
    (
        "rocksample-...-stay",
        "any of the three, where an illegal move or sample costs -100 and leaves the rover in place instead of ending the episode (the DESPOT authors' C++ rules), e.g. gen:rocksample-7-8-stay",
    ),
    (
        "random-S-A-O",
        "a seeded random model with S states, A actions, O observations (5 successors, 3 observations per state, seed 0)",
    ),
];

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
    /// The domain's knowledge for online search, where the generator has
    /// some (RockSample).
    pub knowledge: Option<RockSampleKnowledge>,
}

pub fn load(spec: &str) -> Result<Loaded> {
    let source = ModelSource::parse(spec);
    let label = source.label();
    let (model, warnings, knowledge) = match &source {
        ModelSource::File(path) => {
            // The reader's errors name the file.
            let parsed = load_model_with(path, &crate::cli::read_options()).context("cannot load model")?;
            (parsed.model, parsed.warnings, None)
        }
        ModelSource::Generated(name) => {
            let (model, knowledge) = generate(name)?;
            (model, Vec::new(), knowledge)
        }
    };
    Ok(Loaded {
        model,
        warnings,
        label,
        knowledge,
    })
}

/// The numbers after `prefix-` in `name`, separated by `-`.
fn numbers(name: &str, prefix: &str, count: usize) -> Option<Vec<usize>> {
    let rest = name.strip_prefix(prefix)?.strip_prefix('-')?;
    let parts: Vec<usize> = rest.split('-').map(str::parse).collect::<Result<_, _>>().ok()?;
    (parts.len() == count).then_some(parts)
}

/// The model `gen:NAME` names, with its domain's search knowledge where it
/// has some.
fn generate(name: &str) -> Result<(Pomdp, Option<RockSampleKnowledge>)> {
    use pomdp_classic::rocksample::RockSampleParams;
    use pomdp_core::Check;
    let (base, stay) = match name.strip_suffix("-stay") {
        Some(base) => (base, true),
        None => (name, false),
    };
    let (base, exponential) = match base.strip_suffix("-exp") {
        Some(base) => (base, true),
        None => (base, false),
    };
    let rocksample = |v: &[usize], d0: Option<usize>| RockSampleParams {
        half_efficiency_distance: d0.map(|d| d as f64),
        exponential_sensor: exponential,
        illegal_actions_stay: stay,
        ..RockSampleParams::new(v[0], v[1])
    };
    let within_budget = |params: RockSampleParams| -> Result<(Pomdp, Option<RockSampleKnowledge>)> {
        let checked = params.check()?;
        let (needed, budget) = (checked.estimated_bytes(), crate::cli::read_options().memory_budget);
        if needed > budget {
            bail!(
                "gen:{name} would need about {} to build, more than the memory budget of {} (--memory-budget)",
                gib(needed),
                gib(budget)
            );
        }
        Ok((checked.build()?, Some(checked.knowledge())))
    };
    if let Some(v) = numbers(base, "rocksample", 2) {
        return within_budget(rocksample(&v, None));
    }
    if let Some(v) = numbers(base, "rocksample", 3)
        && !exponential
    {
        return within_budget(rocksample(&v, Some(v[2])));
    }
    if let Some(v) = numbers(name, "random", 3) {
        let p = pomdp_classic::random::RandomParams {
            states: v[0],
            actions: v[1],
            observations: v[2],
            successors: v[0].min(5),
            observations_per_state: v[2].min(3),
            ..Default::default()
        };
        return Ok((p.build()?, None));
    }
    let model = match name {
        "tiger" => pomdp_classic::tiger::TigerParams::default().build()?,
        "tag" => pomdp_classic::tag::TagParams::default().build()?,
        "tag-ends" => pomdp_classic::tag::TagParams {
            tagging_ends: true,
            ..Default::default()
        }
        .build()?,
        _ => {
            let known: Vec<String> = GENERATED.iter().map(|(n, d)| format!("  gen:{n}  {d}")).collect();
            bail!(
                "unknown generated model `gen:{}`; known:\n{}",
                crate::cli::shown(name),
                known.join("\n")
            )
        }
    };
    Ok((model, None))
}

/// Prints the reader's warnings to standard error.
pub fn print_warnings(warnings: &[Warning]) {
    for w in warnings {
        eprintln!("{w}");
    }
}

impl ModelSource {
    /// The file to read, if the model is one.
    pub fn file(&self) -> Option<&Path> {
        match self {
            Self::File(p) => Some(p),
            Self::Generated(_) => None,
        }
    }
}

/// Checks, before any work, that `output` names a model format we write,
/// can be written, and is not the model `input` names (if any).
pub fn check_model_output(input: Option<&str>, output: &Path) -> Result<()> {
    pomdp_core::ModelFormat::from_path(output)?;
    let mut files = crate::output::Files::new().output(output);
    if let Some(path) = input.map(ModelSource::parse).as_ref().and_then(ModelSource::file) {
        files = files.input(path);
    }
    files.check()
}

/// Bytes for a message: GiB with one decimal, or whole MiB below 1 GiB.
fn gib(bytes: u64) -> String {
    if bytes >= 1 << 30 {
        format!("{:.1} GiB", bytes as f64 / (1u64 << 30) as f64)
    } else {
        format!("{:.0} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_classic::rocksample::RockSampleParams;

    #[test]
    fn rocksample_names_choose_the_sensor_and_the_rules() {
        let build = |p: RockSampleParams| p.build().unwrap();
        let standard = RockSampleParams::new(5, 5);
        let cases = [
            ("rocksample-5-5", standard.clone()),
            (
                "rocksample-5-5-exp",
                RockSampleParams {
                    exponential_sensor: true,
                    ..standard.clone()
                },
            ),
            (
                "rocksample-5-5-9",
                RockSampleParams {
                    half_efficiency_distance: Some(9.0),
                    ..standard.clone()
                },
            ),
            (
                "rocksample-5-5-exp-stay",
                RockSampleParams {
                    exponential_sensor: true,
                    illegal_actions_stay: true,
                    ..standard.clone()
                },
            ),
            (
                "rocksample-5-5-stay",
                RockSampleParams {
                    illegal_actions_stay: true,
                    ..standard.clone()
                },
            ),
        ];
        for (name, params) in cases {
            let (model, knowledge) = generate(name).unwrap();
            assert_eq!(model, build(params), "{name}");
            assert!(knowledge.is_some(), "{name}");
        }
        // The standard [5,5] is not the e^-d one.
        assert_ne!(
            generate("rocksample-5-5").unwrap().0,
            generate("rocksample-5-5-exp").unwrap().0
        );
        assert!(generate("tiger").unwrap().1.is_none());
        for bad in ["rocksample-5-5-9-exp", "rocksample-5-5-stay-exp", "rocksample-5"] {
            assert!(generate(bad).is_err(), "{bad}");
        }
    }
}
