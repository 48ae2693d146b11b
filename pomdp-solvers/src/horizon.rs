//! Infinite-horizon discounted versus finite-horizon solving.

use pomdp_core::Pomdp;
use pomdp_core::capabilities::{Rewards, Sizes};

use crate::error::{Error, Result, echo};
use pomdp_core::InvalidParameter;

/// The largest value magnitude a model may imply for the solvers:
/// `max |R| / (1 - gamma)`, or `H max |R|` over a finite horizon `H`, must
/// stay within it ([`Error::ValueOverflow`] otherwise). The solvers add and
/// subtract values of that size (gaps, interpolations, backups), so a
/// margin of many orders of magnitude below `f64::MAX` keeps those sums
/// finite.
pub const VALUE_LIMIT: f64 = 1e300;

/// How far ahead a solver plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Horizon {
    /// The discounted infinite horizon (discount below 1).
    Infinite,
    /// Exactly this many steps, discounted by the model's discount (which
    /// may be 1). Solvers start from zero value and do one Bellman step per
    /// iteration, so the result after `H` iterations is the `H`-step value.
    /// A run stopped after `k < H` iterations reports its `k`-step values
    /// plus the best (upper bounds) or worst (lower bounds) reward for each
    /// of the `H - k` steps left, so that its bounds and its policy's
    /// values stay bounds of the `H`-step problem.
    Finite(usize),
}

impl Horizon {
    /// The horizon for a model and an optional `--horizon`. An undiscounted
    /// model without one is an error, never a divergent iteration.
    pub fn for_model(model: &impl Sizes, horizon: Option<usize>) -> Result<Self> {
        match horizon {
            Some(0) => Err(Error::InvalidParameter(InvalidParameter {
                name: "horizon",
                message: "must be at least 1".into(),
            })),
            Some(h) => Ok(Self::Finite(h)),
            None => Self::Infinite.require_discount(model).map(|()| Self::Infinite),
        }
    }

    /// `sum_{t = done}^{H - 1} gamma^t`: the weight of the steps that an
    /// `H`-step iteration which has done `done` Bellman steps (from zero)
    /// has not planned yet. Its `done`-step values plus a per-step reward
    /// bound times this weight bound the `H`-step values, which keeps the
    /// bounds of a run cut short valid; 0 once all `H` are done, and for
    /// the infinite horizon, whose iterates start from a bound already.
    pub(crate) fn unplanned_weight(self, done: usize, discount: f64) -> f64 {
        let Self::Finite(h) = self else { return 0.0 };
        let left = h.saturating_sub(done);
        if left == 0 {
            0.0
        } else if discount >= 1.0 {
            left as f64
        } else {
            discount.powf(done as f64) * (1.0 - discount.powf(left as f64)) / (1.0 - discount)
        }
    }

    /// [`Error::NeedsHorizon`] for the infinite horizon of an undiscounted
    /// model, whose values would start from infinity.
    pub(crate) fn require_discount(self, model: &impl Sizes) -> Result<()> {
        if matches!(self, Self::Infinite) && model.discount() >= 1.0 {
            Err(Error::NeedsHorizon)
        } else {
            Ok(())
        }
    }
}

impl Horizon {
    /// The factor from the largest reward to the largest value: `1 / (1 -
    /// gamma)` for the infinite horizon, `min(H, 1 / (1 - gamma))` for `H`
    /// steps; with the operation in words, `/ (1 - discount 0.95)` or
    /// `x 100 steps`.
    fn value_factor(self, discount: f64) -> (f64, String) {
        let discounted = (discount < 1.0).then(|| 1.0 / (1.0 - discount));
        let by_discount = || format!("/ (1 - discount {discount})");
        match (self, discounted) {
            (Self::Finite(h), Some(d)) if d < h as f64 => (d, by_discount()),
            (Self::Finite(h), _) => (h as f64, format!("x {h} steps")),
            (Self::Infinite, Some(d)) => (d, by_discount()),
            (Self::Infinite, None) => (f64::INFINITY, "x an undiscounted infinite horizon".to_string()),
        }
    }
}

/// Checks that `model`'s values over `horizon` stay within [`VALUE_LIMIT`]
/// (see there); `name(s, a)` names the state and the action of a reward in
/// the error.
pub(crate) fn check_value_scale(
    model: &impl Rewards,
    horizon: Horizon,
    name: impl Fn(usize, usize) -> (String, String),
) -> Result<()> {
    let mut largest: Option<(usize, usize, f64)> = None;
    for a in 0..model.num_actions() {
        for (s, &r) in model.reward_column(a).iter().enumerate() {
            if largest.is_none_or(|(_, _, x)| r.abs() > x.abs()) {
                largest = Some((s, a, r));
            }
        }
    }
    let Some((s, a, reward)) = largest else {
        return Ok(());
    };
    let (factor, over) = horizon.value_factor(model.discount());
    let scale = reward.abs() * factor;
    if scale <= VALUE_LIMIT {
        return Ok(());
    }
    let (state, action) = name(s, a);
    Err(Error::ValueOverflow {
        state,
        action,
        reward,
        over,
        scale,
    })
}

/// [`check_value_scale`] with the model's own names for the state and the
/// action.
pub(crate) fn check_model_value_scale(model: &Pomdp, horizon: Horizon) -> Result<()> {
    check_value_scale(model, horizon, |s, a| {
        (echo(model.states().name(s)), echo(model.actions().name(a)))
    })
}

/// [`check_value_scale`] for a model known only by its parts, which name
/// states and actions by index.
pub(crate) fn check_indexed_value_scale(model: &impl Rewards, horizon: Horizon) -> Result<()> {
    check_value_scale(model, horizon, |s, a| (format!("state {s}"), format!("action {a}")))
}
