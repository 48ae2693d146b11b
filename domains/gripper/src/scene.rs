//! Scenes for the grasp simulator: a seeded distribution of objects and the
//! geometry of the whole hand (palm and both fingers) against them.
//!
//! The distribution (`docs/grasp-domain.md`, "The task"): a circle or a
//! regular convex polygon, of size (diameter, or circumdiameter) uniform in
//! a range (10 to 30 mm by default),
//! placed below and beside the hand, at a uniform orientation, with a
//! friction coefficient uniform in `[mu_min, mu_max]`. A scene is rejected
//! and redrawn while the resting hand would touch the object, so every
//! scene starts without contact.
//!
//! Positions are in the palm frame with the right J1 at the origin, in
//! metres; the hand's centreline is `x = -palm_width / 2`.
//!
//! ```
//! use pomdp_gripper::GripperConfig;
//! use pomdp_gripper::scene::{HandPose, draw_scene};
//!
//! let config = GripperConfig::default_config()?;
//! let scenes = &config.params.scenes;
//! let scene = draw_scene(&config, scenes, 7, 0)?;
//! // Reproducible, and clear of the resting hand.
//! assert_eq!(scene, draw_scene(&config, scenes, 7, 0)?);
//! let rest = (config.phi1, config.phi2);
//! let hand = HandPose::new(&config, nalgebra::Point2::origin(), rest, rest);
//! assert!(hand.clearance(&scene.shape) > 0.0);
//! assert!((config.params.mu_min..=config.params.mu_max).contains(&scene.mu));
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```

use nalgebra::Point2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::config::GripperConfig;
use crate::error::{Error, Result, in_section};
use crate::geometry::Shape;
use crate::kinematics::{Finger, FingerPose};

pub use crate::config::sections::SceneParams;

/// One drawn scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The object, fixed in the scene frame: the palm frame of the hand at
    /// its start, its right J1 at the origin.
    pub shape: Shape,
    /// The Coulomb friction coefficient between the object and the
    /// fingers, in `[mu_min, mu_max]`.
    pub mu: f64,
    /// The object's centre `(x, y)` (m): the disc's centre or the regular
    /// polygon's, what the Grasp success test asks about.
    pub centre: (f64, f64),
}

/// The whole hand at a base position and finger angles: where its joints
/// and tips are, in the scene frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPose {
    /// The right finger's J1; the left one is `palm_width` to the left.
    pub base: Point2<f64>,
    /// The right finger's joints and tip.
    pub right: FingerPose,
    /// The left finger's joints and tip, the mirror image of a right
    /// finger at the left finger's angles.
    pub left: FingerPose,
}

/// The finger of a configuration, [`Finger::from_config`]: its lengths,
/// stiffnesses and rest angles, with joint stops at the grid's ranges.
pub fn finger_of(config: &GripperConfig) -> Finger {
    Finger::from_config(config)
}

impl HandPose {
    /// Both fingers with the given angles (`right`, `left`, each
    /// `(theta1, theta2)` in radians), each measured in its own finger's
    /// convention (flexion toward the centreline), the right J1 at `base`.
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use pomdp_gripper::{GripperConfig, scene::HandPose};
    ///
    /// let config = GripperConfig::default_config()?;
    /// let w = config.params.palm_width;
    /// let rest = (config.phi1, config.phi2);
    /// let hand = HandPose::new(&config, Point2::new(0.01, 0.02), rest, rest);
    /// // Mirror images in the centreline x = 0.01 - w / 2.
    /// assert!((hand.left.j1 - Point2::new(0.01 - w, 0.02)).norm() < 1e-15);
    /// assert!((hand.left.tip.x + hand.right.tip.x - 2.0 * (0.01 - w / 2.0)).abs() < 1e-15);
    /// // The point between the J2 joints lies between the fingers.
    /// assert!(hand.encloses(Point2::new(0.01 - w / 2.0, hand.right.j2.y)));
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn new(config: &GripperConfig, base: Point2<f64>, right: (f64, f64), left: (f64, f64)) -> Self {
        let f = finger_of(config);
        let w = config.params.palm_width;
        let r = f.pose(base, right.0, right.1);
        let l0 = f.mirrored_pose(w, left.0, left.1);
        let shift = base - Point2::origin();
        let left = FingerPose {
            j1: l0.j1 + shift,
            j2: l0.j2 + shift,
            tip: l0.tip + shift,
        };
        Self { base, right: r, left }
    }

    /// The grasp polygon J1L, J2L, tipL, tipR, J2R, J1R (`L` the left
    /// finger, `R` the right), whose inside holds a grasped object's centre
    /// (`gripper-model.md`, section 7).
    pub fn grasp_polygon(&self) -> [Point2<f64>; 6] {
        [
            self.left.j1,
            self.left.j2,
            self.left.tip,
            self.right.tip,
            self.right.j2,
            self.right.j1,
        ]
    }

    /// Whether a point lies inside the grasp polygon (even-odd rule, so the
    /// polygon need not be convex).
    pub fn encloses(&self, p: Point2<f64>) -> bool {
        let poly = self.grasp_polygon();
        let mut inside = false;
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Whether a disc (centre, radius in m) lies wholly inside the grasp
    /// polygon: its centre inside, and no edge nearer than the radius.
    pub fn contains_disc(&self, centre: Point2<f64>, radius: f64) -> bool {
        let poly = self.grasp_polygon();
        self.encloses(centre)
            && (0..poly.len()).all(|i| {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let e = b - a;
                let t = ((centre - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
                (a + t * e - centre).norm() >= radius
            })
    }

    /// The smallest signed distance (m) from the object to the hand's
    /// segments (the palm, J1L to J1R, and both fingers' links): positive
    /// when the hand is clear of it, negative when a segment enters it.
    pub fn clearance(&self, shape: &Shape) -> f64 {
        let segments = [
            (self.left.j1, self.right.j1),
            (self.right.j1, self.right.j2),
            (self.right.j2, self.right.tip),
            (self.left.j1, self.left.j2),
            (self.left.j2, self.left.tip),
        ];
        segments
            .iter()
            .map(|&(a, b)| shape.segment_distance(a, b).0)
            .fold(f64::INFINITY, f64::min)
    }
}

/// Draws scene `index` of the distribution `params` for the hand of
/// `config`, reproducibly: scene `index` of `seed` is the same whatever
/// else is drawn (each index has its own stream of the seed's generator),
/// so scenes can be drawn in parallel and in any order.
///
/// The object's size (diameter, or circumdiameter) is uniform in
/// `params.size`, its centre's `x` uniform in `params.offset_x` from the
/// centreline, and the top of its bounding circle uniform in
/// `params.gap_below_tips` below the lower resting tip. A draw that the
/// resting hand would touch is redrawn.
///
/// # Errors
///
/// [`Error::InvalidSection`] naming `scenes.field` when `params` are out of
/// the ranges of [`SceneParams::check`], and [`Error::Simulation`] when
/// 1000 draws in a row touch the resting hand.
pub fn draw_scene(config: &GripperConfig, params: &SceneParams, seed: u64, index: u64) -> Result<Scene> {
    params.validate().map_err(in_section("scenes"))?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let rest = HandPose::new(
        config,
        Point2::origin(),
        (config.phi1, config.phi2),
        (config.phi1, config.phi2),
    );
    let tips_y = rest.right.tip.y.min(rest.left.tip.y);
    let centreline = -config.params.palm_width / 2.0;
    let uniform = |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| lo + (hi - lo) * rng.random::<f64>();
    for _ in 0..1000 {
        let radius = uniform(&mut rng, params.size) / 2.0;
        let cx = centreline + uniform(&mut rng, params.offset_x);
        let cy = tips_y - uniform(&mut rng, params.gap_below_tips) - radius;
        let mu = uniform(&mut rng, (config.params.mu_min, config.params.mu_max));
        let shape = if rng.random::<f64>() < params.circle_probability {
            Shape::Circle {
                centre: (cx, cy),
                radius,
            }
        } else {
            let sides = params.polygon_sides[rng.random_range(0..params.polygon_sides.len())];
            let angle = uniform(&mut rng, (0.0, std::f64::consts::TAU));
            Shape::regular_polygon((cx, cy), radius, sides, angle, params.corner_radius)
        };
        if rest.clearance(&shape) > 0.0 {
            return Ok(Scene {
                shape,
                mu,
                centre: (cx, cy),
            });
        }
    }
    Err(Error::Simulation(
        "no scene without initial contact in 1000 draws: widen gap_below_tips".into(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> GripperConfig {
        GripperConfig::default_config().unwrap()
    }

    #[test]
    fn hand_is_mirror_symmetric_and_encloses_what_lies_between_the_fingers() {
        let c = config();
        let hand = HandPose::new(&c, Point2::origin(), (c.phi1, c.phi2), (c.phi1, c.phi2));
        let w = c.params.palm_width;
        assert!((hand.left.j1 - Point2::new(-w, 0.0)).norm() < 1e-15);
        assert!((hand.left.tip.x + w + hand.right.tip.x).abs() < 1e-15);
        assert!((hand.left.tip.y - hand.right.tip.y).abs() < 1e-15);
        // The midpoint between the J2 joints lies inside; a point below the
        // tips or beside the palm does not.
        let mid = Point2::new(-w / 2.0, hand.right.j2.y);
        assert!(hand.encloses(mid));
        assert!(!hand.encloses(Point2::new(-w / 2.0, hand.right.tip.y - 0.01)));
        assert!(!hand.encloses(Point2::new(0.05, -0.01)));
    }

    #[test]
    fn scenes_are_reproducible_start_without_contact_and_respect_ranges() {
        let c = config();
        let params = SceneParams::default().check().unwrap();
        for i in 0..50 {
            let a = draw_scene(&c, &params, 7, i).unwrap();
            assert_eq!(a, draw_scene(&c, &params, 7, i).unwrap());
            assert!((c.params.mu_min..=c.params.mu_max).contains(&a.mu));
            let rest = HandPose::new(&c, Point2::origin(), (c.phi1, c.phi2), (c.phi1, c.phi2));
            assert!(rest.clearance(&a.shape) > 0.0);
            let size = match &a.shape {
                Shape::Circle { radius, .. } => *radius,
                Shape::Polygon { vertices, .. } => {
                    ((vertices[0].0 - a.centre.0).powi(2) + (vertices[0].1 - a.centre.1).powi(2)).sqrt()
                }
            };
            assert!((0.010 - 1e-12..=0.030 + 1e-12).contains(&(2.0 * size)), "{size}");
        }
        assert_ne!(
            draw_scene(&c, &params, 7, 0).unwrap(),
            draw_scene(&c, &params, 8, 0).unwrap()
        );
    }

    #[test]
    fn drawing_from_unchecked_parameters_is_an_error_not_a_panic() {
        let c = config();
        // Polygons only with no side count to choose from, and a side count
        // that no polygon can have.
        for (circle_probability, polygon_sides) in [(0.0, Vec::new()), (0.5, vec![usize::MAX])] {
            let params = SceneParams {
                circle_probability,
                polygon_sides,
                ..SceneParams::default()
            };
            let e = draw_scene(&c, &params, 7, 0).unwrap_err();
            assert!(
                matches!(
                    &e,
                    Error::InvalidSection {
                        section: "scenes",
                        field: "polygon_sides",
                        ..
                    }
                ),
                "{e:?}"
            );
        }
    }

    #[test]
    fn bad_scene_parameters_are_errors() {
        let bad = |f: fn(&mut SceneParams)| {
            let mut p = SceneParams::default();
            f(&mut p);
            p.check().is_err()
        };
        assert!(bad(|p| p.size = (0.0, 0.01)));
        assert!(bad(|p| p.size = (0.03, 0.01)));
        assert!(bad(|p| p.circle_probability = 1.5));
        assert!(bad(|p| p.polygon_sides = vec![2]));
        assert!(!bad(|p| {
            p.circle_probability = 1.0;
            p.polygon_sides.clear();
        }));
    }
}
