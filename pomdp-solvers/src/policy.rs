//! Policies represented by alpha vectors: acting on the best vector at the
//! belief ([`AlphaVectorPolicy`]), or by a one-step lookahead on their value
//! ([`LookaheadPolicy`]).

use pomdp_core::{Belief, BeliefUpdater, Policy, Pomdp, SourcePos, Warning};
use rand::RngCore;
use serde::{Deserialize, Serialize};

use crate::alpha::AlphaSet;
use crate::error::{Error, Result};
use crate::fingerprint::ModelFingerprint;

/// What the value `max_k b . alpha_k` of a policy's vectors means.
///
/// Policy files keep it where their format has room (see
/// [`crate::policy_file`]); a file that does not say reads as
/// [`BoundKind::Unknown`], and [`AlphaVectorPolicy::assuming`] supplies what
/// the caller knows. Written in files and on the command line as `lower`,
/// `upper`, `none` and `unknown` ([`BoundKind::name`], [`str::parse`]).
///
/// # Examples
///
/// ```
/// use pomdp_solvers::BoundKind;
///
/// assert_eq!("upper".parse::<BoundKind>()?, BoundKind::Upper);
/// assert_eq!(BoundKind::Lower.name(), "lower");
/// assert!("sideways".parse::<BoundKind>().is_err());
/// # Ok::<(), pomdp_solvers::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum BoundKind {
    /// A lower bound on the optimal value (and the value of the policy the
    /// vectors describe): PBVI, Perseus, HSVI, blind policies.
    Lower,
    /// An upper bound on the optimal value: QMDP, FIB.
    Upper,
    /// Neither: the greedy rule's immediate rewards.
    None,
    /// Not known: the vectors of a policy file that does not say what they
    /// bound, such as pomdp-solve's `.alpha` files and the `.policy` files
    /// SARSOP writes. Reported as no bound, like [`BoundKind::None`].
    Unknown,
}

impl BoundKind {
    /// Every kind, in declaration order.
    pub const ALL: [Self; 4] = [Self::Lower, Self::Upper, Self::None, Self::Unknown];

    /// The kind's name in policy files and on the command line: `lower`,
    /// `upper`, `none` or `unknown`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lower => "lower",
            Self::Upper => "upper",
            Self::None => "none",
            Self::Unknown => "unknown",
        }
    }
}

impl std::fmt::Display for BoundKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for BoundKind {
    type Err = Error;

    /// The kind [`BoundKind::name`] names; an
    /// [`Error::InvalidParameter`] for any other word.
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            pomdp_core::InvalidParameter::new("bound", format!("`{s}` is not lower, upper, none or unknown")).into()
        })
    }
}

/// Acts by `argmax_k b . alpha_k` and takes the action of the best vector.
///
/// # Examples
///
/// ```
/// use pomdp_core::{Belief, Policy};
/// use pomdp_solvers::{AlphaSet, AlphaVectorPolicy, BoundKind};
///
/// // Tiger's one-step rewards: listen (0), open the left (1) or the right
/// // door (2), with the tiger behind the left (state 0) or the right one.
/// let alphas = AlphaSet::from_vectors(2, [(0, vec![-1.0, -1.0]), (1, vec![-100.0, 10.0]), (2, vec![10.0, -100.0])])?;
/// let policy = AlphaVectorPolicy::new("one step", BoundKind::Lower, alphas);
/// let uniform = Belief::from_dense(&[0.5, 0.5])?;
/// // Listening (-1) beats opening a door (-45) when unsure...
/// assert_eq!(policy.best_action(&uniform), 0);
/// assert_eq!(policy.value(&uniform), Some(-1.0));
/// // ...but not when the tiger is surely on the left: 0.95 * 10 - 0.05 * 100.
/// assert_eq!(policy.best_action(&Belief::from_dense(&[0.95, 0.05])?), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// Serialised (the `.ron` policy file) it is its fields, `model` left out
/// where there is none; reading refuses any other field, a policy without
/// vectors and vectors that do not fit the recorded model's sizes, and
/// checks the vectors as [`AlphaSet`] does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PolicyData")]
pub struct AlphaVectorPolicy {
    /// Name of the solver that made it (`file` for a policy read from a
    /// file that does not name one).
    pub solver: String,
    /// What the vectors' value `max_k b . alpha_k` bounds; only a lower
    /// bound is reported as the policy's value ([`Policy::value`]).
    pub bound: BoundKind,
    /// The vectors, each tagged with the action its plan starts with.
    pub alphas: AlphaSet,
    /// The fingerprint of the model the vectors were computed for, where
    /// known: the solvers built by [`crate::SolverConfig::build`] and
    /// [`crate::Pbvi`], [`crate::Perseus`] and [`crate::Hsvi`] record it,
    /// `.policy` and `.ron` files keep it, and
    /// [`AlphaVectorPolicy::check_fits`] compares it with the model a
    /// policy is used on. `None` for an `.alpha` file, a `.policy` file of
    /// SARSOP's, or a policy made by [`AlphaVectorPolicy::new`] (see
    /// [`AlphaVectorPolicy::for_model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelFingerprint>,
}

/// An [`AlphaVectorPolicy`]'s fields as a file gives them, before the
/// checks of [`AlphaVectorPolicy::try_from`].
#[derive(Deserialize)]
#[serde(rename = "AlphaVectorPolicy", deny_unknown_fields)]
struct PolicyData {
    solver: String,
    bound: BoundKind,
    alphas: AlphaSet,
    #[serde(default)]
    model: Option<ModelFingerprint>,
}

impl TryFrom<PolicyData> for AlphaVectorPolicy {
    type Error = String;

    /// The policy, if it has a vector to act on and its vectors fit the
    /// sizes of the model it records.
    fn try_from(data: PolicyData) -> std::result::Result<Self, String> {
        if data.alphas.is_empty() {
            return Err("the policy has no vectors".into());
        }
        if let Some(misfit) = data.model.as_ref().and_then(|m| m.misfit(&data.alphas)) {
            return Err(misfit);
        }
        Ok(Self {
            model: data.model,
            ..Self::new(data.solver, data.bound, data.alphas)
        })
    }
}

impl AlphaVectorPolicy {
    /// A policy from the name of the solver that made it, what its vectors
    /// bound, and the vectors.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_core::Policy;
    /// use pomdp_solvers::{AlphaVectorPolicy, Blind, BoundKind, Check, Horizon, Termination, solve};
    ///
    /// let model = TigerParams::default().build()?;
    /// let b0 = model.start_belief();
    /// let mut blind = Blind::new(&model, b0.clone(), Horizon::Infinite, 1e-3)?;
    /// solve(&mut blind, &Termination::default().check()?, &mut [])?;
    /// let policy = AlphaVectorPolicy::new("blind", BoundKind::Lower, blind.alpha_set());
    /// policy.check_fits(&model)?;
    /// // A lower bound is the policy's value: listening forever, -1 / (1 - 0.95).
    /// assert_eq!(policy.best_action(&b0), model.action_index("listen")?);
    /// assert!((policy.value(&b0).unwrap() + 20.0).abs() < 1e-9);
    /// // The same vectors, not known to bound anything, report no value.
    /// let unknown = AlphaVectorPolicy::new("blind", BoundKind::Unknown, blind.alpha_set());
    /// assert_eq!(unknown.value(&b0), None);
    /// assert_eq!(unknown.vector_value(&b0), policy.vector_value(&b0));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(solver: impl Into<String>, bound: BoundKind, alphas: AlphaSet) -> Self {
        Self {
            solver: solver.into(),
            bound,
            alphas,
            model: None,
        }
    }

    /// The policy, recording `model`'s fingerprint as the model it was
    /// computed for (replacing any it had), so that its files can be
    /// checked against the model they are used on.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::{AlphaSet, AlphaVectorPolicy, BoundKind, Error};
    /// use pomdp_solvers::fingerprint::{ModelDifference, ModelFingerprint};
    ///
    /// let tiger = TigerParams::default().build()?;
    /// let alphas = AlphaSet::from_vectors(2, [(0, vec![-20.0, -20.0])])?;
    /// let policy = AlphaVectorPolicy::new("blind", BoundKind::Lower, alphas).for_model(&tiger);
    /// assert_eq!(policy.model, Some(ModelFingerprint::of(&tiger)));
    /// policy.check_fits(&tiger)?;
    /// // Another Tiger of the same sizes and names, listening for free.
    /// let free = TigerParams { listen_reward: 0.0, ..TigerParams::default() }.build()?;
    /// let e = policy.check_fits(&free).unwrap_err();
    /// assert!(matches!(e, Error::OtherModel { differs: ModelDifference::Numbers, .. }), "{e}");
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn for_model(self, model: &Pomdp) -> Self {
        Self {
            model: Some(ModelFingerprint::of(model)),
            ..self
        }
    }

    /// The policy with `bound` as what its vectors bound where it does not
    /// know ([`BoundKind::Unknown`]): what the caller knows of a file that
    /// does not say, such as a `.policy` file of SARSOP's (lower bounds).
    /// A policy that knows keeps its kind if it is `bound`, and is an error
    /// ([`Error::BoundConflict`]) otherwise; assuming
    /// [`BoundKind::Unknown`] changes nothing.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_solvers::policy_file::parse_alpha;
    /// use pomdp_solvers::BoundKind;
    ///
    /// // pomdp-solve's `.alpha` format has no room to say what the vectors bound.
    /// let read = parse_alpha("0\n-81.5975 3.01448\n", "tiger.alpha")?;
    /// assert_eq!(read.bound, BoundKind::Unknown);
    /// let lower = read.assuming(BoundKind::Lower)?;
    /// assert_eq!(lower.bound, BoundKind::Lower);
    /// // Once known, the kind is not overridden.
    /// assert!(lower.clone().assuming(BoundKind::Upper).is_err());
    /// assert_eq!(lower.assuming(BoundKind::Unknown)?.bound, BoundKind::Lower);
    /// # Ok::<(), pomdp_solvers::Error>(())
    /// ```
    pub fn assuming(mut self, bound: BoundKind) -> Result<Self> {
        match (self.bound, bound) {
            (BoundKind::Unknown, _) => self.bound = bound,
            (_, BoundKind::Unknown) => {}
            (recorded, assumed) if recorded != assumed => return Err(Error::BoundConflict { recorded, assumed }),
            _ => {}
        }
        Ok(self)
    }

    /// The action of the best vector at `belief` (action 0 for an empty set).
    pub fn best_action(&self, belief: &Belief) -> usize {
        self.alphas.best(belief).map_or(0, |(k, _)| self.alphas.action(k))
    }

    /// `max_k b . alpha_k`.
    pub fn vector_value(&self, belief: &Belief) -> f64 {
        self.alphas.value(belief)
    }

    /// Checks that the vectors fit a model: the model the policy records
    /// (its fingerprint, where it has one) is this one, and the vectors
    /// have one entry per state and actions the model has. A recorded
    /// fingerprint that differs is [`Error::OtherModel`], naming what
    /// differs; the rest [`Error::PolicyMismatch`]. A policy without a
    /// fingerprint is checked on its sizes alone:
    /// [`AlphaVectorPolicy::check_model`] also says so, as a warning.
    pub fn check_fits(&self, model: &Pomdp) -> Result<()> {
        if let Some(recorded) = self.model {
            let actual = ModelFingerprint::of(model);
            if let Some(differs) = recorded.difference(&actual) {
                return Err(Error::OtherModel {
                    differs,
                    recorded,
                    model: actual,
                });
            }
        }
        if self.alphas.num_states() != model.num_states() {
            return Err(Error::PolicyMismatch(format!(
                "vectors have {} entries, the model has {} states",
                self.alphas.num_states(),
                model.num_states()
            )));
        }
        if let Some((k, (a, _))) = self
            .alphas
            .iter()
            .enumerate()
            .find(|(_, (a, _))| *a >= model.num_actions())
        {
            return Err(Error::PolicyMismatch(format!(
                "vector {k} has action {a}, the model has {} actions",
                model.num_actions()
            )));
        }
        if self.alphas.is_empty() {
            return Err(Error::PolicyMismatch("the policy has no vectors".into()));
        }
        Ok(())
    }

    /// [`AlphaVectorPolicy::check_fits`], and a warning for a policy that
    /// records no model fingerprint, which could then be checked on its
    /// sizes only: the policy's file (named `file` in the warning's
    /// position) may be of another model of the same sizes. Warnings are
    /// returned for the caller to show.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_solvers::policy_file::parse_alpha;
    ///
    /// let tiger = TigerParams::default().build()?;
    /// // pomdp-solve's `.alpha` format has no room for a fingerprint.
    /// let policy = parse_alpha("0\n-20 -20\n", "blind.alpha")?;
    /// let warnings = policy.check_model(&tiger, "blind.alpha")?;
    /// assert_eq!(warnings.len(), 1);
    /// assert!(warnings[0].to_string().starts_with("blind.alpha:1:1: warning: the policy records no model"));
    /// assert!(policy.for_model(&tiger).check_model(&tiger, "blind.ron")?.is_empty());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn check_model(&self, model: &Pomdp, file: &str) -> Result<Vec<Warning>> {
        self.check_fits(model)?;
        Ok(match self.model {
            Some(_) => Vec::new(),
            None => vec![Warning {
                pos: SourcePos::new(file, 1, 1),
                message: "the policy records no model fingerprint (an `.alpha` file, a SARSOP `.policy` file or an \
                    older one), so only its sizes were checked: it may be a policy for another model of the same sizes"
                    .into(),
            }],
        })
    }
}

impl Policy for AlphaVectorPolicy {
    fn action(&self, belief: &Belief, _rng: &mut dyn RngCore) -> usize {
        self.best_action(belief)
    }

    /// The vectors' value where it is a lower bound, so that an evaluation
    /// can be checked against it; `None` otherwise (an upper bound, no
    /// bound, or a file's vectors of unknown kind).
    fn value(&self, belief: &Belief) -> Option<f64> {
        (self.bound == BoundKind::Lower).then(|| self.vector_value(belief))
    }

    fn name(&self) -> String {
        self.solver.clone()
    }
}

/// One-step lookahead on a value function:
/// `argmax_a R(b, a) + gamma sum_o Pr(o | b, a) V(tau(b, a, o))`.
pub struct LookaheadPolicy<'m> {
    model: &'m Pomdp,
    values: AlphaVectorPolicy,
}

impl<'m> LookaheadPolicy<'m> {
    /// The lookahead over the value of `values` on `model`; an error
    /// ([`Error::PolicyMismatch`]) if the vectors do not fit the model (see
    /// [`AlphaVectorPolicy::check_fits`]).
    pub fn new(model: &'m Pomdp, values: AlphaVectorPolicy) -> Result<Self> {
        values.check_fits(model)?;
        Ok(Self { model, values })
    }

    /// The lookahead value of each action at `belief`.
    pub fn action_values(&self, belief: &Belief) -> Vec<f64> {
        let m = self.model;
        // One updater per call: lookahead already costs |A||O| value
        // evaluations, so the O(|S|) scratch does not dominate.
        let mut updater = BeliefUpdater::new(m);
        (0..m.num_actions())
            .map(|a| {
                let future: f64 = updater
                    .update_all(belief, a)
                    .into_iter()
                    .flatten()
                    .map(|u| u.probability * self.values.vector_value(&u.belief))
                    .sum();
                belief.dot(m.reward_column(a)) + m.discount() * future
            })
            .collect()
    }
}

impl Policy for LookaheadPolicy<'_> {
    fn action(&self, belief: &Belief, _rng: &mut dyn RngCore) -> usize {
        let q = self.action_values(belief);
        (0..q.len()).fold(0, |best, a| if q[a] > q[best] { a } else { best })
    }

    fn value(&self, belief: &Belief) -> Option<f64> {
        (self.values.bound == BoundKind::Lower)
            .then(|| self.action_values(belief).into_iter().fold(f64::NEG_INFINITY, f64::max))
    }

    fn name(&self) -> String {
        format!("{}+lookahead", self.values.solver)
    }
}
