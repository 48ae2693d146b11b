//! Rigid objects for the grasp simulator: circles and convex polygons, with
//! the signed distance and outward normal that penalty contacts need.
//!
//! Everything is in the palm frame of `gripper-model.md` (origin at the
//! right finger's J1, `x` away from the hand's centreline, `y` up), in
//! metres. Signed distances are negative inside the object.
//!
//! ```
//! use nalgebra::Point2;
//! use pomdp_gripper::geometry::Shape;
//!
//! // A 10-mm disc 50 mm below J1; a point 20 mm from its centre is 10 mm
//! // outside it, and the outward normal there points at the point.
//! let disc = Shape::Circle { centre: (0.0, -0.05), radius: 0.01 }.check()?;
//! let p = disc.proximity(Point2::new(0.02, -0.05));
//! assert!((p.signed_distance - 0.01).abs() < 1e-15);
//! assert!((p.boundary - Point2::new(0.01, -0.05)).norm() < 1e-15);
//! assert!((p.normal.x - 1.0).abs() < 1e-15);
//! # Ok::<(), pomdp_gripper::Error>(())
//! ```

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use pomdp_core::InvalidParameter;

/// A fixed rigid object in the palm frame (metres), as written in scene
/// files. [`Shape::check`] validates it; [`Shape::prepare`] turns it into
/// the form that many proximity queries use.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre `(x, y)` in the palm frame (m).
        centre: (f64, f64),
        /// Radius (m), positive.
        radius: f64,
    },
    /// Vertices in counter-clockwise order; must be strictly convex. With
    /// a positive `corner_radius` the corners are rounded off by arcs of
    /// that radius (the faces stay where the vertices put them), so that
    /// the contact normal turns continuously as a contact passes a corner:
    /// the equilibrium solve needs a continuous force.
    Polygon {
        /// Corners `(x, y)` in the palm frame (m), counter-clockwise, at
        /// least three. With rounding these are the corners of the faces'
        /// lines, not points of the object.
        vertices: Vec<(f64, f64)>,
        /// Radius (m) of the arcs that round every corner; 0 (the default
        /// when a file leaves it out) keeps sharp corners. It must fit
        /// inside every corner.
        #[serde(default)]
        corner_radius: f64,
    },
}

/// The nearest boundary point of an object to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// Distance (m) from the query point to the boundary, positive outside
    /// the object and negative inside it (minus the penetration depth).
    pub signed_distance: f64,
    /// The nearest point on the boundary, in the palm frame.
    pub boundary: Point2<f64>,
    /// The object's outward unit normal at [`Proximity::boundary`]: the
    /// query point is `boundary + signed_distance * normal`.
    pub normal: Vector2<f64>,
}

impl Shape {
    /// Checks the shape: a positive radius, or at least three vertices in
    /// counter-clockwise order forming a strictly convex polygon, with a
    /// non-negative corner radius small enough to fit inside every corner.
    /// Every coordinate must be finite.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidConfig`] naming `object`, saying what is wrong.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::geometry::Shape;
    ///
    /// let square = vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    /// let ok = Shape::Polygon { vertices: square.clone(), corner_radius: 0.1 };
    /// assert!(ok.check().is_ok());
    /// // Clockwise order is rejected ...
    /// let clockwise: Vec<_> = square.iter().rev().copied().collect();
    /// assert!(Shape::Polygon { vertices: clockwise, corner_radius: 0.0 }.check().is_err());
    /// // ... and so is a rounding wider than the square's half-width.
    /// assert!(Shape::Polygon { vertices: square, corner_radius: 0.6 }.check().is_err());
    /// ```
    pub fn check(self) -> Result<Self> {
        let bad = |message: String| {
            Error::InvalidConfig(InvalidParameter {
                name: "object",
                message,
            })
        };
        match &self {
            Shape::Circle { radius, centre } => {
                if !(*radius > 0.0 && radius.is_finite() && centre.0.is_finite() && centre.1.is_finite()) {
                    return Err(bad(format!(
                        "circle radius {radius} must be positive and the centre finite"
                    )));
                }
            }
            Shape::Polygon {
                vertices,
                corner_radius,
            } => {
                if !(*corner_radius >= 0.0 && corner_radius.is_finite()) {
                    return Err(bad(format!("corner radius {corner_radius} must be non-negative")));
                }
                if vertices.len() < 3 {
                    return Err(bad(format!(
                        "a polygon needs at least 3 vertices, got {}",
                        vertices.len()
                    )));
                }
                let n = vertices.len();
                for i in 0..n {
                    let (a, b, c) = (vertices[i], vertices[(i + 1) % n], vertices[(i + 2) % n]);
                    let cross = (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0);
                    if cross.is_nan() || cross <= 0.0 {
                        return Err(bad(format!(
                            "polygon vertices must be counter-clockwise and strictly convex (turn at vertex {} is not)",
                            (i + 1) % n
                        )));
                    }
                }
                if *corner_radius > 0.0 && Shape::polygon_core(vertices, *corner_radius).is_none() {
                    return Err(bad(format!(
                        "corner radius {corner_radius} is too large for the polygon (it must fit inside every corner)"
                    )));
                }
            }
        }
        Ok(self)
    }

    /// The polygon whose Minkowski sum with a disc of radius `rounding` is
    /// the rounded polygon: every edge moved inward by `rounding`. `None`
    /// when that leaves no strictly convex polygon.
    fn polygon_core(vertices: &[(f64, f64)], rounding: f64) -> Option<Vec<(f64, f64)>> {
        let n = vertices.len();
        let core: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let v = inset_vertex(vertices, i, rounding);
                (v.x, v.y)
            })
            .collect();
        let convex = (0..n).all(|i| {
            let (a, b, c) = (core[i], core[(i + 1) % n], core[(i + 2) % n]);
            let (e1, e2) = (Vector2::new(b.0 - a.0, b.1 - a.1), Vector2::new(c.0 - b.0, c.1 - b.1));
            // Each core edge keeps the direction of its original edge.
            let (o1, o2) = (vertices[(i + 1) % n], vertices[(i + 2) % n]);
            let original = Vector2::new(o2.0 - o1.0, o2.1 - o1.1);
            e1.perp(&e2) > 0.0 && e2.dot(&original) > 0.0
        });
        convex.then_some(core)
    }

    /// The smallest signed distance (m, negative when the segment enters
    /// the object) from the object to the segment `a b`, and where on the
    /// segment it is, as `t` in `[0, 1]` for the point `a + t (b - a)`. See
    /// [`PreparedShape::segment_distance`]; this prepares the shape on every
    /// call.
    pub fn segment_distance(&self, a: Point2<f64>, b: Point2<f64>) -> (f64, f64) {
        self.prepare().segment_distance(a, b)
    }

    /// The shape with what every proximity query needs computed once (see
    /// [`PreparedShape`]). It does not check the shape: call
    /// [`Shape::check`] first.
    pub fn prepare(&self) -> PreparedShape {
        let kind = match self {
            Shape::Circle { centre, radius } => Prepared::Circle {
                centre: Point2::new(centre.0, centre.1),
                radius: *radius,
            },
            Shape::Polygon {
                vertices,
                corner_radius,
            } => {
                let rounding = corner_radius.max(0.0);
                let n = vertices.len();
                let corner: Vec<Point2<f64>> = (0..n)
                    .map(|i| {
                        if rounding > 0.0 {
                            inset_vertex(vertices, i, rounding)
                        } else {
                            Point2::new(vertices[i].0, vertices[i].1)
                        }
                    })
                    .collect();
                let edges = (0..n)
                    .map(|i| {
                        let (a, b) = (corner[i], corner[(i + 1) % n]);
                        let e = b - a;
                        Edge {
                            a,
                            e,
                            inv_length2: 1.0 / e.norm_squared(),
                            // Outward normal of a counter-clockwise edge.
                            out: Vector2::new(e.y, -e.x).normalize(),
                        }
                    })
                    .collect();
                Prepared::Polygon { rounding, edges }
            }
        };
        PreparedShape {
            kind,
            bounding: self.bounding_circle(),
        }
    }

    /// A circle that contains the object: `(centre, radius)`, in metres.
    /// For a polygon the centre is the mean of the vertices and the radius
    /// the distance to the farthest vertex, which contains the polygon but
    /// need not be the smallest such circle.
    ///
    /// # Examples
    ///
    /// ```
    /// use pomdp_gripper::geometry::Shape;
    ///
    /// // A regular hexagon's vertices lie on its circumcircle.
    /// let hexagon = Shape::regular_polygon((0.1, -0.2), 0.015, 6, 0.3, 0.001);
    /// let (centre, radius) = hexagon.bounding_circle();
    /// assert!((centre.x - 0.1).abs() < 1e-15 && (centre.y + 0.2).abs() < 1e-15);
    /// assert!((radius - 0.015).abs() < 1e-15);
    /// ```
    pub fn bounding_circle(&self) -> (Point2<f64>, f64) {
        match self {
            Shape::Circle { centre, radius } => (Point2::new(centre.0, centre.1), *radius),
            Shape::Polygon { vertices, .. } => {
                let n = vertices.len().max(1) as f64;
                let (sx, sy) = vertices.iter().fold((0.0, 0.0), |(x, y), v| (x + v.0, y + v.1));
                let c = Point2::new(sx / n, sy / n);
                let r = vertices
                    .iter()
                    .map(|v| (Point2::new(v.0, v.1) - c).norm())
                    .fold(0.0, f64::max);
                (c, r)
            }
        }
    }

    /// Signed distance (m, negative inside), nearest boundary point and
    /// outward normal at `p` (see [`Proximity`]). Many queries on one shape
    /// are faster on [`Shape::prepare`]'s result.
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use pomdp_gripper::geometry::Shape;
    ///
    /// // The unit square, its corners rounded by 0.25: the corner is an arc
    /// // about (0.75, 0.75), so (2, 2) is 1.25 sqrt(2) - 0.25 away.
    /// let square = Shape::Polygon {
    ///     vertices: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
    ///     corner_radius: 0.25,
    /// };
    /// let p = square.proximity(Point2::new(2.0, 2.0));
    /// assert!((p.signed_distance - (1.25 * 2f64.sqrt() - 0.25)).abs() < 1e-12);
    /// // Inside, 0.1 from the right face: depth 0.1, normal +x.
    /// let q = square.proximity(Point2::new(0.9, 0.5));
    /// assert!((q.signed_distance + 0.1).abs() < 1e-12 && (q.normal.x - 1.0).abs() < 1e-12);
    /// ```
    pub fn proximity(&self, p: Point2<f64>) -> Proximity {
        self.prepare().proximity(p)
    }

    /// A regular polygon with `sides` vertices, circumradius `radius` (m),
    /// centred at `centre`, its first vertex at `angle` (radians,
    /// counter-clockwise from `+x`), its corners rounded by `corner_radius`
    /// (m). The vertices are counter-clockwise; the result is not checked
    /// (see [`Shape::check`]).
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use pomdp_gripper::geometry::Shape;
    ///
    /// // A square of circumradius sqrt(2) with a vertex at 45 deg: the
    /// // axis-aligned square [-1, 1]^2.
    /// let square = Shape::regular_polygon((0.0, 0.0), 2f64.sqrt(), 4, std::f64::consts::FRAC_PI_4, 0.0);
    /// let square = square.check()?;
    /// let p = square.proximity(Point2::new(3.0, 0.0));
    /// assert!((p.signed_distance - 2.0).abs() < 1e-12);
    /// # Ok::<(), pomdp_gripper::Error>(())
    /// ```
    pub fn regular_polygon(centre: (f64, f64), radius: f64, sides: usize, angle: f64, corner_radius: f64) -> Self {
        let vertices = (0..sides)
            .map(|k| {
                let a = angle + std::f64::consts::TAU * k as f64 / sides as f64;
                (centre.0 + radius * a.cos(), centre.1 + radius * a.sin())
            })
            .collect();
        Shape::Polygon {
            vertices,
            corner_radius,
        }
    }
}

/// The minimiser in `[lo, hi]` of a convex (or unimodal) function, by
/// golden-section search: each of the `iterations` narrows the bracket by
/// 0.618, and the result is the final bracket's midpoint. It only looks
/// inside the bracket: compare with the ends when the minimum may lie at
/// one of them.
///
/// # Examples
///
/// ```
/// use pomdp_gripper::geometry::golden_section_min;
///
/// // 60 iterations leave a bracket of 0.618^60, about 3e-13.
/// let x = golden_section_min(|x| (x - 0.3) * (x - 0.3), 0.0, 1.0, 60);
/// assert!((x - 0.3).abs() < 1e-9);
/// ```
pub fn golden_section_min(f: impl Fn(f64) -> f64, lo: f64, hi: f64, iterations: usize) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let (mut c, mut d) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..iterations {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// A shape ready for many proximity queries: the contact search asks for
/// the signed distance about a hundred times per link and Newton
/// evaluation, so a rounded polygon's core vertices, its edges and their
/// unit normals (square roots and divisions) are computed once, when a
/// simulation starts, rather than at every query. [`Shape`] stays the form
/// that is written in files and passed around; this one is derived from it.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedShape {
    kind: Prepared,
    bounding: (Point2<f64>, f64),
}

#[derive(Debug, Clone, PartialEq)]
enum Prepared {
    Circle {
        centre: Point2<f64>,
        radius: f64,
    },
    /// The core polygon (the faces moved inward by `rounding`; the polygon
    /// itself when `rounding` is 0), whose Minkowski sum with a disc of
    /// radius `rounding` is the object.
    Polygon {
        rounding: f64,
        edges: Vec<Edge>,
    },
}

/// One counter-clockwise edge of a core polygon, from `a` to `a + e`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Edge {
    a: Point2<f64>,
    e: Vector2<f64>,
    inv_length2: f64,
    /// Outward unit normal.
    out: Vector2<f64>,
}

impl PreparedShape {
    /// A circle that contains the object: `(centre, radius)`, in metres
    /// (see [`Shape::bounding_circle`]).
    pub fn bounding_circle(&self) -> (Point2<f64>, f64) {
        self.bounding
    }

    /// Signed distance (m, negative inside), nearest boundary point and
    /// outward normal at `p` (see [`Proximity`]). At a disc's centre, where
    /// every direction is nearest, the normal is `+y`.
    pub fn proximity(&self, p: Point2<f64>) -> Proximity {
        match &self.kind {
            Prepared::Circle { centre, radius } => {
                let d = p - centre;
                let dist = d.norm();
                // At the centre any direction is nearest; pick +y.
                let normal = if dist > 0.0 { d / dist } else { Vector2::new(0.0, 1.0) };
                Proximity {
                    signed_distance: dist - radius,
                    boundary: centre + *radius * normal,
                    normal,
                }
            }
            Prepared::Polygon { rounding, edges } => {
                let core = polygon_proximity(edges, p);
                Proximity {
                    signed_distance: core.signed_distance - rounding,
                    boundary: core.boundary + *rounding * core.normal,
                    normal: core.normal,
                }
            }
        }
    }

    /// The signed distance (m, negative inside) at `p` alone: what the
    /// deepest-point search needs, cheaper than [`PreparedShape::proximity`].
    pub fn signed_distance(&self, p: Point2<f64>) -> f64 {
        match &self.kind {
            Prepared::Circle { centre, radius } => (p - centre).norm() - radius,
            Prepared::Polygon { rounding, edges } => polygon_signed_distance(edges, p) - rounding,
        }
    }

    /// The smallest signed distance (m, negative when the segment enters
    /// the object) from the object to the segment `a b`, and where on the
    /// segment it is, as `t` in `[0, 1]` for the point `a + t (b - a)`, in
    /// closed form: for a circle the segment's point nearest the centre;
    /// for a polygon an end, a crossing of two edge planes, or a vertex's
    /// projection onto the segment. The ends are evaluated at `a` and `b`
    /// themselves, so that a deepest point at an end has exactly the end's
    /// signed distance.
    ///
    /// # Examples
    ///
    /// ```
    /// use nalgebra::Point2;
    /// use pomdp_gripper::geometry::Shape;
    ///
    /// // A horizontal segment 5 mm above a disc's centre (radius 10 mm)
    /// // reaches 5 mm into it, at its midpoint.
    /// let disc = Shape::Circle { centre: (0.0, 0.0), radius: 0.01 }.prepare();
    /// let (depth, t) = disc.segment_distance(Point2::new(-0.02, 0.005), Point2::new(0.02, 0.005));
    /// assert!((depth + 0.005).abs() < 1e-15 && (t - 0.5).abs() < 1e-15);
    /// ```
    pub fn segment_distance(&self, a: Point2<f64>, b: Point2<f64>) -> (f64, f64) {
        let d = self.segment_depth(a, b);
        (d.deepest, d.t)
    }

    /// [`PreparedShape::segment_distance`] with the signed distances at the
    /// two ends, which the contact search also needs.
    pub(crate) fn segment_depth(&self, a: Point2<f64>, b: Point2<f64>) -> SegmentDepth {
        let e = b - a;
        let t = match &self.kind {
            Prepared::Circle { centre, .. } => {
                let length2 = e.norm_squared();
                if length2 > 0.0 {
                    ((centre - a).dot(&e) / length2).clamp(0.0, 1.0)
                } else {
                    0.0
                }
            }
            Prepared::Polygon { edges, .. } => polygon_deepest(edges, a, e),
        };
        let (at_a, at_b) = (self.signed_distance(a), self.signed_distance(b));
        let inner = (t > 0.0 && t < 1.0).then(|| (self.signed_distance(a + e * t), t));
        let (deepest, t) = [(at_a, 0.0), (at_b, 1.0)]
            .into_iter()
            .chain(inner)
            .fold((f64::INFINITY, 0.0), |best, x| if x.0 < best.0 { x } else { best });
        SegmentDepth { deepest, t, at_a, at_b }
    }
}

/// Where on the segment `a + t e`, `t` in `[0, 1]`, the signed distance to
/// the convex polygon with these edges is smallest. The contact search
/// asks this for every link at every Newton evaluation, and a
/// golden-section search needed fifty distance queries for it; this is
/// exact and takes a handful.
///
/// Where the segment enters the polygon, the signed distance there is the
/// largest of the edge-plane distances, each affine in `t`, so its minimum
/// is at an end or where two planes with slopes of opposite signs (or one
/// flat) cross. Where it misses the polygon, the nearest pair of points of
/// two disjoint convex sets includes a vertex of one of them: an end of the
/// segment, or a polygon vertex's projection onto it.
fn polygon_deepest(edges: &[Edge], a: Point2<f64>, e: Vector2<f64>) -> f64 {
    let plane = |edge: &Edge, t: f64| (a + e * t - edge.a).dot(&edge.out);
    let largest = |t: f64| {
        edges
            .iter()
            .map(|edge| plane(edge, t))
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let mut best = [0.0, 1.0]
        .into_iter()
        .map(|t| (largest(t), t))
        .fold((f64::INFINITY, 0.0), |b, x| if x.0 < b.0 { x } else { b });
    for (i, p) in edges.iter().enumerate() {
        let sp = e.dot(&p.out);
        for q in &edges[i + 1..] {
            let sq = e.dot(&q.out);
            // At a minimum inside (0, 1), one active plane does not fall
            // and another does not rise.
            if sp == sq || (sp > 0.0 && sq > 0.0) || (sp < 0.0 && sq < 0.0) {
                continue;
            }
            let t = (plane(q, 0.0) - plane(p, 0.0)) / (sp - sq);
            if t > 0.0 && t < 1.0 {
                let v = largest(t);
                if v < best.0 {
                    best = (v, t);
                }
            }
        }
    }
    if best.0 < 0.0 {
        return best.1;
    }
    let length2 = e.norm_squared();
    let projections = edges.iter().map(|edge| {
        if length2 > 0.0 {
            ((edge.a - a).dot(&e) / length2).clamp(0.0, 1.0)
        } else {
            0.0
        }
    });
    [0.0, 1.0]
        .into_iter()
        .chain(projections)
        .map(|t| (nearest_on_edges(edges, a + e * t).0, t))
        .fold((f64::INFINITY, 0.0), |b, x| if x.0 < b.0 { x } else { b })
        .1
}

/// The deepest point of a segment `a b` in an object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SegmentDepth {
    /// The smallest signed distance along the segment ...
    pub deepest: f64,
    /// ... at `a + t (b - a)`.
    pub t: f64,
    /// The signed distance at `a`.
    pub at_a: f64,
    /// The signed distance at `b`.
    pub at_b: f64,
}

/// An object the equilibrium solver accepts: a [`Shape`], prepared on each
/// call, or a [`PreparedShape`], prepared once by the caller.
pub trait AsPrepared {
    /// The prepared shape: borrowed when it already is one, computed
    /// otherwise.
    fn as_prepared(&self) -> std::borrow::Cow<'_, PreparedShape>;
}

impl AsPrepared for Shape {
    fn as_prepared(&self) -> std::borrow::Cow<'_, PreparedShape> {
        std::borrow::Cow::Owned(self.prepare())
    }
}

impl AsPrepared for PreparedShape {
    fn as_prepared(&self) -> std::borrow::Cow<'_, PreparedShape> {
        std::borrow::Cow::Borrowed(self)
    }
}

/// Signed distance to a convex polygon given by its counter-clockwise
/// edges, with the nearest boundary point and the outward normal there.
fn polygon_proximity(edges: &[Edge], p: Point2<f64>) -> Proximity {
    let (max_plane, max_plane_normal) = edges
        .iter()
        .fold((f64::NEG_INFINITY, Vector2::new(0.0, 1.0)), |best, edge| {
            let plane = (p - edge.a).dot(&edge.out);
            if plane > best.0 { (plane, edge.out) } else { best }
        });
    if max_plane <= 0.0 {
        // Inside a convex polygon the nearest boundary point lies on the
        // least-violated edge plane.
        return Proximity {
            signed_distance: max_plane,
            boundary: p - max_plane * max_plane_normal,
            normal: max_plane_normal,
        };
    }
    let (dist2, q) = nearest_on_edges(edges, p);
    let dist = dist2.sqrt();
    let normal = if dist > 0.0 { (p - q) / dist } else { max_plane_normal };
    Proximity {
        signed_distance: dist,
        boundary: q,
        normal,
    }
}

/// [`polygon_proximity`]'s signed distance alone.
fn polygon_signed_distance(edges: &[Edge], p: Point2<f64>) -> f64 {
    let max_plane = edges
        .iter()
        .map(|edge| (p - edge.a).dot(&edge.out))
        .fold(f64::NEG_INFINITY, f64::max);
    if max_plane <= 0.0 {
        max_plane
    } else {
        nearest_on_edges(edges, p).0.sqrt()
    }
}

/// The squared distance from `p` to the nearest point of the edges, and
/// that point.
fn nearest_on_edges(edges: &[Edge], p: Point2<f64>) -> (f64, Point2<f64>) {
    let mut best = (f64::INFINITY, p);
    for edge in edges {
        let t = ((p - edge.a).dot(&edge.e) * edge.inv_length2).clamp(0.0, 1.0);
        let q = edge.a + t * edge.e;
        let d2 = (p - q).norm_squared();
        if d2 < best.0 {
            best = (d2, q);
        }
    }
    best
}

/// Vertex `i` of the polygon moved `rounding` inside both of its edges.
fn inset_vertex(vertices: &[(f64, f64)], i: usize, rounding: f64) -> Point2<f64> {
    let n = vertices.len();
    let normal = |k: usize| {
        let (a, b) = (vertices[k % n], vertices[(k + 1) % n]);
        Vector2::new(b.1 - a.1, -(b.0 - a.0)).normalize()
    };
    let (m, k) = (normal(i + n - 1), normal(i));
    let shift = rounding * (m + k) / (1.0 + m.dot(&k));
    Point2::new(vertices[i].0 - shift.x, vertices[i].1 - shift.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_distances_by_hand() {
        let c = Shape::Circle {
            centre: (0.0, -0.1),
            radius: 0.02,
        }
        .check()
        .unwrap();
        let p = c.proximity(Point2::new(0.03, -0.1));
        assert!((p.signed_distance - 0.01).abs() < 1e-15);
        assert!((p.normal - Vector2::new(1.0, 0.0)).norm() < 1e-15);
        let inside = c.proximity(Point2::new(0.0, -0.095));
        assert!((inside.signed_distance + 0.015).abs() < 1e-15);
        assert!((inside.boundary - Point2::new(0.0, -0.08)).norm() < 1e-15);
    }

    #[test]
    fn square_distances_by_hand() {
        let sq = Shape::Polygon {
            vertices: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
            corner_radius: 0.0,
        }
        .check()
        .unwrap();
        // Outside an edge, outside a corner, inside.
        let p = sq.proximity(Point2::new(0.5, 1.5));
        assert!((p.signed_distance - 0.5).abs() < 1e-12 && (p.normal - Vector2::new(0.0, 1.0)).norm() < 1e-12);
        let p = sq.proximity(Point2::new(2.0, 2.0));
        assert!((p.signed_distance - 2f64.sqrt()).abs() < 1e-12);
        assert!((p.boundary - Point2::new(1.0, 1.0)).norm() < 1e-12);
        let p = sq.proximity(Point2::new(0.9, 0.5));
        assert!((p.signed_distance + 0.1).abs() < 1e-12);
        assert!((p.normal - Vector2::new(1.0, 0.0)).norm() < 1e-12);
        assert!((p.boundary - Point2::new(1.0, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn rounded_square_by_hand() {
        let sq = Shape::Polygon {
            vertices: vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)],
            corner_radius: 0.25,
        }
        .check()
        .unwrap();
        // Faces stay put; the corner is an arc about (0.75, 0.75).
        let p = sq.proximity(Point2::new(0.5, 1.5));
        assert!((p.signed_distance - 0.5).abs() < 1e-12);
        let p = sq.proximity(Point2::new(2.0, 2.0));
        assert!((p.signed_distance - (1.25 * 2f64.sqrt() - 0.25)).abs() < 1e-12);
        let h = 0.5f64.sqrt();
        assert!((p.normal - Vector2::new(h, h)).norm() < 1e-12);
        assert!((p.boundary - Point2::new(0.75 + 0.25 * h, 0.75 + 0.25 * h)).norm() < 1e-12);
        // Just inside the arc, the normal is radial from the arc's centre.
        let q = Point2::new(0.75, 0.75) + 0.24 * Vector2::new(0.6, 0.8);
        let p = sq.proximity(q);
        assert!((p.signed_distance + 0.01).abs() < 1e-12);
        assert!((p.normal - Vector2::new(0.6, 0.8)).norm() < 1e-12);
    }

    #[test]
    fn deepest_points_of_segments_match_dense_sampling_and_golden_section() {
        let shapes = [
            Shape::Circle {
                centre: (0.01, -0.02),
                radius: 0.012,
            },
            Shape::regular_polygon((0.0, 0.0), 0.015, 6, 0.3, 0.001),
            Shape::regular_polygon((0.0, 0.0), 0.015, 3, 1.1, 0.001),
            Shape::regular_polygon((0.0, 0.0), 0.015, 4, 0.2, 0.0),
        ];
        for shape in &shapes {
            let prepared = shape.clone().check().unwrap().prepare();
            for k in 0..200 {
                // Deterministic segments of 5 to 70 mm through, beside and
                // far from the object, at every angle.
                let x = k as f64;
                let a = Point2::new(0.04 * (x * 0.713).sin(), 0.04 * (x * 1.37).cos());
                let angle = x * 2.399;
                let length = 0.005 + 0.065 * (0.5 + 0.5 * (x * 0.31).sin());
                let b = a + length * Vector2::new(angle.cos(), angle.sin());
                let (value, t) = prepared.segment_distance(a, b);
                let f = |t: f64| prepared.signed_distance(a + (b - a) * t);
                // The value is the signed distance at the returned point ...
                assert!((f(t) - value).abs() < 1e-15, "{shape:?} {k}");
                // ... no sample of the segment is deeper ...
                let sampled = (0..=4000).map(|i| f(i as f64 / 4000.0)).fold(f64::INFINITY, f64::min);
                assert!(value <= sampled + 1e-15, "{shape:?} {k}: {value} vs {sampled}");
                // ... and a golden-section search (valid since the signed
                // distance is convex along a segment) agrees.
                let g = golden_section_min(f, 0.0, 1.0, 80);
                let golden = f(g).min(f(0.0)).min(f(1.0));
                assert!((value - golden).abs() < 1e-12, "{shape:?} {k}: {value} vs {golden}");
            }
        }
    }

    #[test]
    fn bad_shapes_are_errors() {
        assert!(
            Shape::Circle {
                centre: (0.0, 0.0),
                radius: 0.0
            }
            .check()
            .is_err()
        );
        let clockwise = Shape::Polygon {
            vertices: vec![(0.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, 0.0)],
            corner_radius: 0.0,
        };
        assert!(clockwise.check().is_err());
        assert!(
            Shape::Polygon {
                vertices: vec![(0.0, 0.0), (1.0, 0.0)],
                corner_radius: 0.0,
            }
            .check()
            .is_err()
        );
        assert!(Shape::regular_polygon((0.0, 0.0), 1.0, 6, 0.3, 0.1).check().is_ok());
        // A triangle of circumradius 1 has inradius 0.5: no room for 0.6.
        assert!(Shape::regular_polygon((0.0, 0.0), 1.0, 3, 0.3, 0.6).check().is_err());
    }
}
