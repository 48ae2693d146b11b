//! Parameters checked once into values that nothing can change afterwards:
//! the unchecked-to-checked pattern of linfa's `ParamGuard`. Every
//! parameter struct of the project (solvers, generators, the grasp
//! configuration's sections, the run loop's termination rule) is a plain
//! struct with public fields and defaults; [`Check::check`] validates it
//! and returns its checked form, a newtype declared with [`checked!`](crate::checked!) whose
//! field is private and which derefs to the parameters, read-only.
//!
//! ```
//! use pomdp_core::{Check, checked};
//!
//! /// How many episodes, and how long each.
//! #[derive(Debug, Clone, PartialEq)]
//! pub struct RunParams {
//!     pub episodes: usize,
//! }
//!
//! checked! {
//!     /// Checked [`RunParams`].
//!     #[derive(Debug, Clone, PartialEq)]
//!     pub struct Run(RunParams);
//! }
//!
//! impl Check for RunParams {
//!     type Checked = Run;
//!     type Error = String;
//!     fn check(self) -> Result<Run, String> {
//!         if self.episodes == 0 {
//!             return Err("`episodes` must be at least 1".into());
//!         }
//!         Ok(Run::from_checked(self))
//!     }
//! }
//!
//! let run = RunParams { episodes: 3 }.check()?;
//! assert_eq!(run.episodes, 3); // read through the checked value
//! assert!(RunParams { episodes: 0 }.check().is_err());
//! # Ok::<(), String>(())
//! ```

/// Unchecked parameters that validate into their checked form.
pub trait Check {
    /// The validated form: its field is private, read through `Deref`.
    type Checked;
    /// The error, naming the field at fault.
    type Error;

    /// Validates every field and returns the checked form.
    fn check(self) -> Result<Self::Checked, Self::Error>;
}

/// Declares the checked form of a parameter struct: a newtype whose field
/// is private, that derefs (read-only) to the parameters, and that only
/// the declaring crate can build, through `from_checked` in its
/// [`Check`] impl.
#[macro_export]
macro_rules! checked {
    ($(#[$meta:meta])* $vis:vis struct $name:ident($params:ty);) => {
        $(#[$meta])*
        $vis struct $name($params);

        impl $name {
            /// Wraps parameters that the crate's `check` has validated.
            #[allow(dead_code)]
            pub(crate) fn from_checked(params: $params) -> Self {
                Self(params)
            }

            /// The checked parameters, by value.
            pub fn into_params(self) -> $params {
                self.0
            }
        }

        impl ::std::ops::Deref for $name {
            type Target = $params;

            fn deref(&self) -> &$params {
                &self.0
            }
        }
    };
}
