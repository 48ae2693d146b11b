//! # pomdp-classic
//!
//! Generators for the classic POMDP benchmarks, built in code as validated
//! [`pomdp_core::Pomdp`] models.
//!
//! - [`tiger`]: Tiger (Kaelbling, Littman, Cassandra 1998), 2 states,
//!   3 actions, 2 observations.
//! - [`rocksample`]: RockSample[n, k] (Smith, Simmons 2004),
//!   `n^2 2^k + 1` states, `k + 5` actions, 2 observations, built sparse.
//! - [`tag`]: Tag (Pineau, Gordon, Thrun 2003), 870 states, 5 actions,
//!   30 observations, in the encoding of the corpus's TagAvoid file.
//! - [`random`]: seeded random models with given sizes and sparsity.
//!
//! ```
//! use pomdp_classic::tiger::TigerParams;
//!
//! let model = TigerParams::default().build()?;
//! assert_eq!((model.num_states(), model.num_actions(), model.num_observations()), (2, 3, 2));
//! assert_eq!(model.reward(0, model.action_index("open-left")?), -100.0);
//! # Ok::<(), pomdp_classic::Error>(())
//! ```

pub mod random;
pub mod rocksample;
pub mod tag;
pub mod tiger;

use pomdp_core::InvalidParameter;

/// Checks a discount: in (0, 1].
pub(crate) fn check_discount(discount: f64) -> Result<(), Error> {
    if discount > 0.0 && discount <= 1.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter(InvalidParameter {
            name: "discount",
            message: format!("{discount} is outside (0, 1]"),
        }))
    }
}

/// Checks that a reward is finite.
pub(crate) fn check_finite(name: &'static str, value: f64) -> Result<(), Error> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter(InvalidParameter {
            name,
            message: format!("{value} is not finite"),
        }))
    }
}

/// Errors of the generators: a bad parameter, caught by
/// [`pomdp_core::Check::check`], or a model that failed validation.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A generator parameter outside its range.
    #[error(transparent)]
    InvalidParameter(#[from] pomdp_core::InvalidParameter),
    /// The generated model failed validation (a bug in a generator).
    #[error(transparent)]
    Model(#[from] pomdp_core::Error),
}
