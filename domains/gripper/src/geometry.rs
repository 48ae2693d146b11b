//! Rigid objects for the grasp simulator: circles and convex polygons, with
//! the signed distance and outward normal that penalty contacts need.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A fixed rigid object in the palm frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    Circle {
        centre: (f64, f64),
        radius: f64,
    },
    /// Vertices in counter-clockwise order; must be strictly convex. With
    /// a positive `corner_radius` the corners are rounded off by arcs of
    /// that radius (the faces stay where the vertices put them), so that
    /// the contact normal turns continuously as a contact passes a corner:
    /// the equilibrium solve needs a continuous force.
    Polygon {
        vertices: Vec<(f64, f64)>,
        #[serde(default)]
        corner_radius: f64,
    },
}

/// The nearest boundary point of an object to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proximity {
    /// Negative inside the object: minus the penetration depth.
    pub signed_distance: f64,
    /// The nearest point on the boundary.
    pub boundary: Point2<f64>,
    /// The object's outward unit normal there.
    pub normal: Vector2<f64>,
}

impl Shape {
    /// Checks the shape: a positive radius, or at least three vertices in
    /// counter-clockwise order forming a strictly convex polygon.
    pub fn check(self) -> Result<Self> {
        let bad = |message: String| Error::InvalidConfig {
            field: "object",
            message,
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

    /// The smallest signed distance from the object to the segment `a b`,
    /// and where on the segment (`a + t (b - a)`) it is. The signed distance
    /// to a convex object is convex along a segment, so a golden-section
    /// search finds it; 48 iterations narrow `t` to 1e-10.
    pub fn segment_distance(&self, a: Point2<f64>, b: Point2<f64>) -> (f64, f64) {
        let f = |t: f64| self.proximity(a + (b - a) * t).signed_distance;
        let t = golden_section_min(f, 0.0, 1.0, 48);
        [(0.0, f(0.0)), (1.0, f(1.0)), (t, f(t))]
            .into_iter()
            .map(|(t, v)| (v, t))
            .fold((f64::INFINITY, 0.0), |best, x| if x.0 < best.0 { x } else { best })
    }

    /// A circle that contains the object: `(centre, radius)`.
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

    /// Signed distance, nearest boundary point and outward normal.
    pub fn proximity(&self, p: Point2<f64>) -> Proximity {
        match self {
            Shape::Circle { centre, radius } => {
                let c = Point2::new(centre.0, centre.1);
                let d = p - c;
                let dist = d.norm();
                // At the centre any direction is nearest; pick +y.
                let normal = if dist > 0.0 { d / dist } else { Vector2::new(0.0, 1.0) };
                Proximity {
                    signed_distance: dist - radius,
                    boundary: c + *radius * normal,
                    normal,
                }
            }
            Shape::Polygon {
                vertices,
                corner_radius,
            } if *corner_radius > 0.0 => {
                // The rounded polygon is the core's Minkowski sum with a disc.
                let inner = polygon_proximity(vertices.len(), |i| inset_vertex(vertices, i, *corner_radius), p);
                Proximity {
                    signed_distance: inner.signed_distance - corner_radius,
                    boundary: inner.boundary + *corner_radius * inner.normal,
                    normal: inner.normal,
                }
            }
            Shape::Polygon { vertices, .. } => {
                polygon_proximity(vertices.len(), |i| Point2::new(vertices[i].0, vertices[i].1), p)
            }
        }
    }

    /// A regular polygon with `sides` vertices, circumradius `radius`,
    /// centred at `centre`, rotated by `angle`, its corners rounded by
    /// `corner_radius`.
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

/// The minimiser in `[lo, hi]` of a convex function, by golden-section
/// search: each iteration narrows the bracket by 0.618.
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

/// Signed distance to the convex polygon with vertices `vertex(0..n)`
/// (counter-clockwise).
fn polygon_proximity(n: usize, vertex: impl Fn(usize) -> Point2<f64>, p: Point2<f64>) -> Proximity {
    let mut best: Option<(f64, Point2<f64>)> = None;
    let mut inside = true;
    let mut max_plane = f64::NEG_INFINITY;
    let mut max_plane_normal = Vector2::new(0.0, 1.0);
    for i in 0..n {
        let (a, b) = (vertex(i), vertex((i + 1) % n));
        let e = b - a;
        // Outward normal of a counter-clockwise edge.
        let out = Vector2::new(e.y, -e.x).normalize();
        let plane = (p - a).dot(&out);
        if plane > 0.0 {
            inside = false;
        }
        if plane > max_plane {
            max_plane = plane;
            max_plane_normal = out;
        }
        let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        let q = a + t * e;
        let d = (p - q).norm();
        if best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, q));
        }
    }
    let (dist, q) = best.unwrap_or((0.0, p));
    if inside {
        // Inside a convex polygon the nearest boundary point lies
        // on the least-violated edge plane.
        Proximity {
            signed_distance: max_plane,
            boundary: p - max_plane * max_plane_normal,
            normal: max_plane_normal,
        }
    } else {
        let normal = if dist > 0.0 { (p - q) / dist } else { max_plane_normal };
        Proximity {
            signed_distance: dist,
            boundary: q,
            normal,
        }
    }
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
