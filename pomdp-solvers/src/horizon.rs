//! Infinite-horizon discounted versus finite-horizon solving.

use pomdp_core::capabilities::Sizes;

use crate::error::{Error, Result};
use pomdp_core::InvalidParameter;

/// How far ahead a solver plans.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Horizon {
    /// The discounted infinite horizon (discount below 1).
    Infinite,
    /// Exactly this many steps, discounted by the model's discount (which
    /// may be 1). Solvers start from zero value and do one Bellman step per
    /// iteration, so the result after `H` iterations is the `H`-step value.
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
