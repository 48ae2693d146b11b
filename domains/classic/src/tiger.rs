//! Tiger (Kaelbling, Littman, Cassandra, "Planning and acting in partially
//! observable stochastic domains", Artificial Intelligence 101, 1998).
//!
//! A tiger is behind the left or the right door. Listening costs a little
//! and reports the tiger's side correctly with probability
//! `listen_accuracy`; opening a door ends the round with a reward or a
//! penalty and resets the tiger uniformly. The defaults give the standard
//! `tiger.95` model, whose optimal value at the uniform belief is 19.3714.

use pomdp_core::{ModelParts, ObservationMatrix, Pomdp, SparseMatrix};

use pomdp_core::{Check, checked};

use crate::{Error, check_discount, check_finite};
use pomdp_core::InvalidParameter;

/// Parameters of the Tiger problem; the defaults are the standard
/// `tiger.95` model (accuracy 0.85, rewards -1, +10 and -100, discount 0.95).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "cli", derive(clap::Args))]
pub struct TigerParams {
    /// Probability that listening hears the tiger's true side, in [0.5, 1].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TigerParams::default().listen_accuracy))]
    pub listen_accuracy: f64,
    /// Reward of listening, per listen (a cost, so normally negative); any
    /// finite value.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TigerParams::default().listen_reward, allow_negative_numbers = true))]
    pub listen_reward: f64,
    /// Reward of opening the door without the tiger; any finite value.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TigerParams::default().treasure_reward, allow_negative_numbers = true))]
    pub treasure_reward: f64,
    /// Reward of opening the door with the tiger; any finite value.
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TigerParams::default().tiger_reward, allow_negative_numbers = true))]
    pub tiger_reward: f64,
    /// Discount, in (0, 1].
    #[cfg_attr(feature = "cli", arg(long, default_value_t = TigerParams::default().discount))]
    pub discount: f64,
}

impl Default for TigerParams {
    fn default() -> Self {
        Self {
            listen_accuracy: 0.85,
            listen_reward: -1.0,
            treasure_reward: 10.0,
            tiger_reward: -100.0,
            discount: 0.95,
        }
    }
}

checked! {
    /// Checked [`TigerParams`], ready to build.
    #[derive(Debug, Clone, PartialEq)]
    pub struct Tiger(TigerParams);
}

impl Check for TigerParams {
    type Checked = Tiger;
    type Error = Error;

    fn check(self) -> Result<Tiger, Error> {
        let q = self.listen_accuracy;
        if !(0.5..=1.0).contains(&q) {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "listen_accuracy",
                message: format!("{q} is outside [0.5, 1]"),
            }));
        }
        check_discount(self.discount)?;
        for (name, r) in [
            ("listen_reward", self.listen_reward),
            ("treasure_reward", self.treasure_reward),
            ("tiger_reward", self.tiger_reward),
        ] {
            check_finite(name, r)?;
        }
        Ok(Tiger::from_checked(self))
    }
}

impl TigerParams {
    /// Checks the parameters and builds the model: `check()?.build()`.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_classic::tiger::TigerParams;
    /// use pomdp_core::BeliefUpdater;
    ///
    /// let model = TigerParams { listen_accuracy: 0.7, ..TigerParams::default() }.build()?;
    /// // Listening once from the uniform belief and hearing the tiger on the
    /// // left puts the accuracy on the left.
    /// let listen = model.action_index("listen")?;
    /// let left = model.observation_index("tiger-left")?;
    /// let heard = BeliefUpdater::new(&model).update(&model.start_belief(), listen, left)?;
    /// assert!((heard.belief.get(0) - 0.7).abs() < 1e-12);
    /// assert!(TigerParams { listen_accuracy: 0.3, ..TigerParams::default() }.build().is_err());
    /// # Ok::<(), pomdp_classic::Error>(())
    /// ```
    pub fn build(&self) -> Result<Pomdp, Error> {
        self.clone().check()?.build()
    }
}

impl Tiger {
    /// Builds the model: states `tiger-left`, `tiger-right`; actions
    /// `listen`, `open-left`, `open-right`; observations `tiger-left`,
    /// `tiger-right` (uninformative, each 1/2, after opening a door); a
    /// uniform start belief.
    pub fn build(&self) -> Result<Pomdp, Error> {
        let q = self.listen_accuracy;
        let reset = SparseMatrix::from_rows(2, vec![vec![(0, 0.5), (1, 0.5)]; 2])?;
        let hear = ObservationMatrix::from_rows(&[vec![q, 1.0 - q], vec![1.0 - q, q]])?;
        let noise = ObservationMatrix::from_rows(&[vec![0.5, 0.5], vec![0.5, 0.5]])?;
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        Ok(Pomdp::new(ModelParts {
            states: names(&["tiger-left", "tiger-right"]),
            actions: names(&["listen", "open-left", "open-right"]),
            observations: names(&["tiger-left", "tiger-right"]),
            discount: self.discount,
            start: vec![0.5, 0.5],
            transitions: vec![SparseMatrix::identity(2), reset.clone(), reset],
            observation_probs: vec![hear, noise.clone(), noise],
            rewards: vec![
                vec![self.listen_reward; 2],
                vec![self.tiger_reward, self.treasure_reward],
                vec![self.treasure_reward, self.tiger_reward],
            ],
        })?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pomdp_core::BeliefUpdater;

    #[test]
    fn default_is_the_standard_tiger() {
        let m = TigerParams::default().build().unwrap();
        assert_eq!(m.discount(), 0.95);
        assert_eq!(m.reward(1, 1), 10.0);
        assert_eq!(m.reward(1, 2), -100.0);
        let mut u = BeliefUpdater::new(&m);
        let r = u.update(&m.start_belief(), 0, 0).unwrap();
        assert!((r.belief.get(0) - 0.85).abs() < 1e-12);
        assert!((r.probability - 0.5).abs() < 1e-12);
    }

    #[test]
    fn rejects_accuracy_below_one_half() {
        let p = TigerParams {
            listen_accuracy: 0.4,
            ..TigerParams::default()
        };
        assert!(matches!(
            p.build(),
            Err(Error::InvalidParameter(InvalidParameter { .. }))
        ));
        let p = TigerParams {
            discount: 0.0,
            ..TigerParams::default()
        };
        assert!(matches!(
            p.build(),
            Err(Error::InvalidParameter(InvalidParameter { name: "discount", .. }))
        ));
    }
}
