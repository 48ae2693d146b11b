//! Belief filters: the exact sparse update and a bootstrap particle filter,
//! behind one trait.
//!
//! [`BeliefFilter`] is what an agent uses to track its belief: an initial
//! belief, and the posterior after an action and an observation. The exact
//! [`BeliefUpdater`] implements it for explicit models; [`ParticleFilter`]
//! implements it for any [`GenerativePomdp`].
//!
//! The particle filter is the bootstrap (sampling-importance-resampling)
//! filter of Gordon, Salmond & Smith, "Novel approach to
//! nonlinear/non-Gaussian Bayesian state estimation", IEE Proc. F 140(2),
//! 1993: each particle is propagated through the simulator, weighted by the
//! observation likelihood ([`GenerativePomdp::observation_likelihood`]), or
//! kept only if its simulated observation equals the real one when the
//! domain has no likelihood (the rejection update of POMCP, Silver &
//! Veness, NIPS 2010). The weights are kept from step to step, and the set
//! is resampled to its size by systematic resampling only when its
//! effective size `1 / sum w^2` falls below a quarter of the filter's:
//! resampling at every step would lose states to drift alone (Doucet,
//! Godsill & Andrieu, "On sequential Monte Carlo sampling methods for
//! Bayesian filtering", Statistics and Computing 10, 2000). The start
//! particles come from [`GenerativePomdp::initial_states`], which an
//! explicit model samples systematically.
//!
//! Departures and measurements: Doucet et al. resample below half the
//! size; this filter defaults to a quarter. On RockSample\[7,8\] (whose
//! rocks never change), tracking 20 sensor readings with 1000 particles
//! over 100 episodes (the `generative` integration test), the mean total
//! variation from the exact belief was 0.072 at a half, 0.036 at a
//! quarter, 0.025 at a tenth and 0.006 never resampling; with independent
//! rather than systematic start draws it was 0.16 at a half (over 10
//! episodes).
//!
//! **Particle depletion.** When no particle explains the observation the
//! posterior is empty. A [`Reinvigoration`] hook, called at every
//! resampling, may then add or replace particles, for example
//! states consistent with the observation, or perturbed copies of the
//! survivors. Without one, an empty posterior is
//! [`Error::ParticleDepletion`].
//!
//! # Examples
//!
//! ```
//! use pomdp_core::{BeliefFilter, ParticleFilter, parse_pomdp};
//! use pomdp_core::seeded::stream;
//!
//! let text = "discount: 0.95\nvalues: reward\nstates: left right\nactions: listen\n\
//!             observations: left right\nstart: uniform\nT: listen identity\n\
//!             O: listen\n0.85 0.15\n0.15 0.85\nR: listen : * : * : * -1\n";
//! let model = parse_pomdp(text, "tiger.pomdp")?.model;
//! let mut filter = ParticleFilter::new(10_000)?;
//! let mut rng = stream(3, 0, 0);
//! let prior = filter.initial_belief(&model, &mut rng)?;
//! // Hearing the tiger on the left makes `left` 0.85 likely.
//! let posterior = filter.update(&model, &prior, 0, 0, &mut rng)?;
//! let left = posterior.fraction(|&s| s == 0);
//! assert!((left - 0.85).abs() < 0.02, "{left}");
//! # Ok::<(), pomdp_core::Error>(())
//! ```

use rand::{Rng, RngCore};

use crate::belief::{Belief, BeliefUpdater};
use crate::error::{Error, InvalidParameter, Result};
use crate::generative::GenerativePomdp;
use crate::model::Pomdp;

/// Tracks a belief: an initial belief and Bayes' update after an action
/// and an observation.
pub trait BeliefFilter<M: GenerativePomdp + ?Sized> {
    /// The belief's representation: a [`Belief`] vector, a particle set.
    type Belief: Clone + Send;

    /// The belief before any step.
    fn initial_belief(&mut self, model: &M, rng: &mut dyn RngCore) -> Result<Self::Belief>;

    /// The posterior after `action` and `observation` from `belief`.
    fn update(
        &mut self,
        model: &M,
        belief: &Self::Belief,
        action: usize,
        observation: usize,
        rng: &mut dyn RngCore,
    ) -> Result<Self::Belief>;
}

/// The exact update `p' = p Q(a) B(a, o) / N` on the updater's model (the
/// `model` argument is the same model and is not consulted again).
impl BeliefFilter<Pomdp> for BeliefUpdater<'_> {
    type Belief = Belief;

    fn initial_belief(&mut self, _model: &Pomdp, _rng: &mut dyn RngCore) -> Result<Belief> {
        Ok(self.model().start_belief())
    }

    fn update(
        &mut self,
        _model: &Pomdp,
        belief: &Belief,
        action: usize,
        observation: usize,
        _rng: &mut dyn RngCore,
    ) -> Result<Belief> {
        BeliefUpdater::update(self, belief, action, observation).map(|u| u.belief)
    }
}

/// A belief that can be sampled: what online planners need to draw the
/// states they simulate from.
pub trait SampleBelief<S> {
    /// A state drawn from the belief.
    fn sample_state(&self, rng: &mut dyn RngCore) -> S;

    /// A sampler for many draws from the same belief, such as a planner's
    /// simulations at one decision: by default
    /// [`SampleBelief::sample_state`]; a belief whose single draw is
    /// costly builds a table once instead.
    fn sampler(&self) -> impl Fn(&mut dyn RngCore) -> S + '_ {
        move |rng| self.sample_state(rng)
    }
}

impl<S: Clone> SampleBelief<S> for ParticleBelief<S> {
    fn sample_state(&self, rng: &mut dyn RngCore) -> S {
        self.sample(rng).clone()
    }
}

/// Draws by inverse transform over the belief's support (O(support) per
/// draw).
impl SampleBelief<usize> for Belief {
    fn sample_state(&self, rng: &mut dyn RngCore) -> usize {
        crate::generative::sample_index(self.iter(), self.probs().iter().sum(), rng)
    }

    /// Cumulative probabilities over the support, searched by bisection:
    /// O(log support) per draw.
    fn sampler(&self) -> impl Fn(&mut dyn RngCore) -> usize + '_ {
        let mut acc = 0.0;
        let cumulative: Vec<f64> = self
            .probs()
            .iter()
            .map(|p| {
                acc += p;
                acc
            })
            .collect();
        let states = self.indices();
        move |rng| {
            let u = rng.random::<f64>() * acc;
            let i = cumulative.partition_point(|&c| c <= u);
            states.get(i).or(states.last()).map_or(0, |&s| s as usize)
        }
    }
}

/// A belief as a set of weighted states (weights that sum to one).
#[derive(Debug, Clone, PartialEq)]
pub struct ParticleBelief<S> {
    particles: Vec<S>,
    /// Cumulative weights, the last one 1; empty when all weights are
    /// equal, which makes a draw O(1).
    cumulative: Vec<f64>,
}

impl<S> ParticleBelief<S> {
    /// An equally weighted belief from its particles; [`Error::Belief`]
    /// if there are none.
    pub fn new(particles: Vec<S>) -> Result<Self> {
        if particles.is_empty() {
            return Err(Error::Belief("a particle belief needs at least one particle".into()));
        }
        Ok(Self {
            particles,
            cumulative: Vec::new(),
        })
    }

    /// A belief from particles and their weights (any positive scale);
    /// [`Error::Belief`] if there are no particles, the lengths differ, a
    /// weight is negative or not finite, or all are zero.
    pub fn weighted(particles: Vec<S>, weights: &[f64]) -> Result<Self> {
        if particles.len() != weights.len() {
            return Err(Error::Belief(format!(
                "{} particles but {} weights",
                particles.len(),
                weights.len()
            )));
        }
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(Error::Belief(format!(
                "particle weight {w} is not a finite non-negative number"
            )));
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(Error::Belief("particle weights sum to zero".into()));
        }
        let mut acc = 0.0;
        let mut cumulative: Vec<f64> = weights
            .iter()
            .map(|w| {
                acc += w / total;
                acc
            })
            .collect();
        if let Some(last) = cumulative.last_mut() {
            *last = 1.0;
        }
        let mut b = Self::new(particles)?;
        b.cumulative = cumulative;
        Ok(b)
    }

    /// The particles; their weights are [`ParticleBelief::weight`].
    pub fn particles(&self) -> &[S] {
        &self.particles
    }

    /// The weight of particle `i` (the weights sum to one).
    pub fn weight(&self, i: usize) -> f64 {
        if self.cumulative.is_empty() {
            return 1.0 / self.particles.len() as f64;
        }
        let before = if i == 0 { 0.0 } else { self.cumulative[i - 1] };
        self.cumulative[i] - before
    }

    /// The effective number of particles, `1 / sum_i w_i^2`: the number
    /// itself when the weights are equal.
    pub fn effective_size(&self) -> f64 {
        if self.cumulative.is_empty() {
            return self.particles.len() as f64;
        }
        1.0 / (0..self.particles.len()).map(|i| self.weight(i).powi(2)).sum::<f64>()
    }

    /// Number of particles, at least 1.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// Always false: a particle belief holds at least one particle.
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// A particle drawn by weight.
    pub fn sample(&self, rng: &mut dyn RngCore) -> &S {
        if self.cumulative.is_empty() {
            return &self.particles[rng.random_range(0..self.particles.len())];
        }
        let u: f64 = rng.random();
        let i = self.cumulative.partition_point(|&c| c <= u);
        &self.particles[i.min(self.particles.len() - 1)]
    }

    /// The belief's probability of the event `pred`: the weight of the
    /// particles for which it holds.
    pub fn fraction(&self, pred: impl Fn(&S) -> bool) -> f64 {
        (0..self.particles.len())
            .filter(|&i| pred(&self.particles[i]))
            .map(|i| self.weight(i))
            .sum()
    }
}

impl ParticleBelief<usize> {
    /// The particles' weighted histogram over `num_states` states as a
    /// [`Belief`];
    /// [`Error::Belief`] if a particle is not below `num_states`.
    pub fn to_belief(&self, num_states: usize) -> Result<Belief> {
        let mut mass = vec![0.0; num_states];
        for (i, &s) in self.particles.iter().enumerate() {
            match mass.get_mut(s) {
                Some(c) => *c += self.weight(i),
                None => return Err(Error::Belief(format!("particle {s} is not below {num_states} states"))),
            }
        }
        Belief::from_dense(&mass)
    }
}

/// A remedy for particle depletion, called whenever the filter resamples
/// (when the weights have degenerated to an effective size below half the
/// filter's, or no particle explained the observation, in which case
/// `particles` is empty), with the equally weighted resampled posterior.
/// It may add, remove or replace particles; `target` is the filter's size.
pub trait Reinvigoration<M: GenerativePomdp + ?Sized> {
    /// Adjusts `particles`, the posterior after `action` and `observation`.
    fn reinvigorate(
        &self,
        model: &M,
        action: usize,
        observation: usize,
        particles: &mut Vec<M::State>,
        target: usize,
        rng: &mut dyn RngCore,
    );
}

/// No remedy: an empty posterior is [`Error::ParticleDepletion`].
#[derive(Debug, Clone, Copy, Default)]
pub struct NoReinvigoration;

impl<M: GenerativePomdp + ?Sized> Reinvigoration<M> for NoReinvigoration {
    fn reinvigorate(&self, _: &M, _: usize, _: usize, _: &mut Vec<M::State>, _: usize, _: &mut dyn RngCore) {}
}

/// Any closure with [`Reinvigoration::reinvigorate`]'s arguments is a
/// remedy.
impl<M, F> Reinvigoration<M> for F
where
    M: GenerativePomdp + ?Sized,
    F: Fn(&M, usize, usize, &mut Vec<M::State>, usize, &mut dyn RngCore),
{
    fn reinvigorate(
        &self,
        model: &M,
        action: usize,
        observation: usize,
        particles: &mut Vec<M::State>,
        target: usize,
        rng: &mut dyn RngCore,
    ) {
        self(model, action, observation, particles, target, rng)
    }
}

/// The default [`ParticleFilter::with_resampling_threshold`].
const DEFAULT_RESAMPLE_BELOW: f64 = 0.25;

/// The bootstrap particle filter (see the module docs) with a fixed
/// number of particles and a depletion remedy.
#[derive(Debug, Clone)]
pub struct ParticleFilter<R = NoReinvigoration> {
    particles: usize,
    resample_below: f64,
    reinvigoration: R,
    weights: Vec<f64>,
}

impl ParticleFilter {
    /// A filter of `particles` particles (at least 1) without a depletion
    /// remedy.
    pub fn new(particles: usize) -> Result<Self> {
        if particles == 0 {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "particles",
                message: "must be at least 1".into(),
            }));
        }
        Ok(Self {
            particles,
            resample_below: DEFAULT_RESAMPLE_BELOW,
            reinvigoration: NoReinvigoration,
            weights: Vec::new(),
        })
    }
}

impl<R> ParticleFilter<R> {
    /// The same filter with `remedy` called after every update.
    pub fn with_reinvigoration<R2>(self, remedy: R2) -> ParticleFilter<R2> {
        ParticleFilter {
            particles: self.particles,
            resample_below: self.resample_below,
            reinvigoration: remedy,
            weights: self.weights,
        }
    }

    /// The same filter resampling when the effective size falls below
    /// `fraction` of its particles (default 1/4), in `[0, 1]`: 0 resamples
    /// only when the set has lost particles (no particle explained the
    /// observation, or the rejection update dropped some), 1 at every
    /// step. [`Error::InvalidParameter`] outside `[0, 1]`.
    ///
    /// Where states do not change much between steps, each resampling
    /// only adds sampling error; where they spread, resampling keeps the
    /// particles where the mass is. See the module docs for measurements.
    pub fn with_resampling_threshold(mut self, fraction: f64) -> Result<Self> {
        if !(0.0..=1.0).contains(&fraction) {
            return Err(Error::InvalidParameter(InvalidParameter {
                name: "resampling threshold",
                message: format!("{fraction} is not a fraction in [0, 1]"),
            }));
        }
        self.resample_below = fraction;
        Ok(self)
    }

    /// The fraction of the particles below which the effective size
    /// triggers a resampling.
    pub fn resampling_threshold(&self) -> f64 {
        self.resample_below
    }

    /// The number of particles the filter keeps.
    pub fn num_particles(&self) -> usize {
        self.particles
    }
}

impl<M, R> BeliefFilter<M> for ParticleFilter<R>
where
    M: GenerativePomdp + ?Sized,
    R: Reinvigoration<M>,
{
    type Belief = ParticleBelief<M::State>;

    fn initial_belief(&mut self, model: &M, rng: &mut dyn RngCore) -> Result<Self::Belief> {
        ParticleBelief::new(model.initial_states(self.particles, rng))
    }

    fn update(
        &mut self,
        model: &M,
        belief: &Self::Belief,
        action: usize,
        observation: usize,
        rng: &mut dyn RngCore,
    ) -> Result<Self::Belief> {
        let n = self.particles;
        let mut proposed = Vec::with_capacity(belief.len());
        self.weights.clear();
        for (i, s) in belief.particles.iter().enumerate() {
            let step = model.step(s, action, rng);
            let likelihood = match model.observation_likelihood(action, &step.next_state, observation) {
                Some(p) if p.is_finite() && p > 0.0 => p,
                Some(_) => 0.0,
                None if step.observation == observation => 1.0,
                None => 0.0,
            };
            let w = belief.weight(i) * likelihood;
            if w > 0.0 {
                proposed.push(step.next_state);
                self.weights.push(w);
            }
        }
        // Resample only when the weights have degenerated or the set is
        // not the filter's size: resampling at every step would lose
        // states to drift alone.
        let total: f64 = self.weights.iter().sum();
        let squares: f64 = self.weights.iter().map(|w| (w / total).powi(2)).sum();
        let degenerate = proposed.is_empty() || 1.0 / squares < self.resample_below * n as f64;
        if !degenerate && proposed.len() == n {
            return ParticleBelief::weighted(proposed, &self.weights);
        }
        let mut posterior = systematic_resample(&proposed, &self.weights, n, rng);
        self.reinvigoration
            .reinvigorate(model, action, observation, &mut posterior, n, rng);
        if posterior.is_empty() {
            return Err(Error::ParticleDepletion { action, observation });
        }
        ParticleBelief::new(posterior)
    }
}

/// `n` draws from `states` in proportion to `weights` by systematic
/// resampling (one uniform offset, `n` evenly spaced pointers), which
/// keeps every state of weight at least `total / n`. Empty if `states` is.
pub(crate) fn systematic_resample<S: Clone>(states: &[S], weights: &[f64], n: usize, rng: &mut dyn RngCore) -> Vec<S> {
    let total: f64 = weights.iter().sum();
    if states.is_empty() || total <= 0.0 {
        return Vec::new();
    }
    let step = total / n as f64;
    let mut pointer = rng.random::<f64>() * step;
    let mut out = Vec::with_capacity(n);
    let mut cumulative = weights[0];
    let mut i = 0;
    for _ in 0..n {
        while pointer > cumulative && i + 1 < states.len() {
            i += 1;
            cumulative += weights[i];
        }
        out.push(states[i].clone());
        pointer += step;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tests::tiger;
    use crate::seeded::stream;

    #[test]
    fn systematic_resampling_keeps_proportions_to_one_particle() {
        let mut rng = stream(1, 0, 0);
        let out = systematic_resample(&[0, 1, 2], &[0.5, 0.25, 0.25], 100, &mut rng);
        let count = |k| out.iter().filter(|&&s| s == k).count() as i64;
        // Systematic resampling gives each state floor or ceil of n * w.
        assert!((count(0) - 50).abs() <= 1 && (count(1) - 25).abs() <= 1 && (count(2) - 25).abs() <= 1);
        assert_eq!(out.len(), 100);
    }

    #[test]
    fn the_filter_tracks_the_exact_tiger_belief() {
        let m = tiger();
        let mut exact = BeliefUpdater::new(&m);
        let mut filter = ParticleFilter::new(20_000).unwrap();
        let mut rng = stream(2, 0, 0);
        let mut b = BeliefFilter::initial_belief(&mut exact, &m, &mut rng).unwrap();
        let mut p = filter.initial_belief(&m, &mut rng).unwrap();
        // Hear left, left, right: exact 0.85^2*0.15 / (... ) on the left.
        for o in [0, 0, 1] {
            b = BeliefFilter::update(&mut exact, &m, &b, 0, o, &mut rng).unwrap();
            p = filter.update(&m, &p, 0, o, &mut rng).unwrap();
        }
        let left = p.fraction(|&s| s == 0);
        assert!((left - 0.85).abs() < 0.015, "{left} vs {}", b.get(0));
        assert!((b.get(0) - 0.85).abs() < 1e-12);
    }

    #[test]
    fn the_resampling_threshold_is_a_fraction_and_one_resamples_every_step() {
        for bad in [-0.1, 1.5, f64::NAN] {
            assert!(ParticleFilter::new(10).unwrap().with_resampling_threshold(bad).is_err());
        }
        let m = tiger();
        let mut rng = stream(6, 0, 0);
        let mut always = ParticleFilter::new(100)
            .unwrap()
            .with_resampling_threshold(1.0)
            .unwrap();
        let mut never = ParticleFilter::new(100)
            .unwrap()
            .with_resampling_threshold(0.0)
            .unwrap();
        let prior = always.initial_belief(&m, &mut rng).unwrap();
        // One reading of 0.85 leaves weights 0.85 and 0.15 on 50 particles
        // each: effective size 100 / (0.85^2 + 0.15^2) * (0.85 + 0.15)^2 / 2.
        let kept = never.update(&m, &prior, 0, 0, &mut rng).unwrap();
        let expected = 100.0 / (2.0 * (0.85f64.powi(2) + 0.15f64.powi(2)));
        assert!(
            (kept.effective_size() - expected).abs() < 1e-9,
            "{}",
            kept.effective_size()
        );
        let resampled = always.update(&m, &prior, 0, 0, &mut rng).unwrap();
        assert_eq!(resampled.effective_size(), 100.0);
        assert_eq!(resampled.particles().iter().filter(|&&s| s == 0).count(), 85);
    }

    #[test]
    fn depletion_is_an_error_unless_a_remedy_refills() {
        // A model where observation 1 never occurs in state 0.
        let m = crate::PomdpBuilder::new(["a", "b"], ["stay"], ["see-a", "see-b"])
            .transitions_from(|s, _| [(s, 1.0)])
            .shared_observations_from(|s| [(s, 1.0)])
            .start([(0, 1.0)])
            .discount(0.9)
            .build()
            .unwrap()
            .model;
        let mut rng = stream(4, 0, 0);
        let mut filter = ParticleFilter::new(10).unwrap();
        let prior = filter.initial_belief(&m, &mut rng).unwrap();
        assert!(matches!(
            filter.update(&m, &prior, 0, 1, &mut rng),
            Err(Error::ParticleDepletion {
                action: 0,
                observation: 1
            })
        ));
        let mut refilled = ParticleFilter::new(10).unwrap().with_reinvigoration(
            |_: &Pomdp, _, o, ps: &mut Vec<usize>, n, _: &mut dyn RngCore| {
                if ps.is_empty() {
                    ps.extend(std::iter::repeat_n(o, n));
                }
            },
        );
        let b = refilled.update(&m, &prior, 0, 1, &mut rng).unwrap();
        assert!((b.fraction(|&s| s == 1) - 1.0).abs() < 1e-12);
    }
}
