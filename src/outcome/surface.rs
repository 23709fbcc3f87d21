//! Surface accuracy of the front net: how far its nodes lie from the design paraboloid and
//! from the paraboloid that fits them best.
//!
//! A paraboloid with its axis along +z: z = z_v + ((x - x_v)^2 + (y - y_v)^2) / (4 F).
//! For a point at height offset dz = z - z_p(x, y) above the surface, the distance along the
//! surface normal is, to first order in dz / F, dn = dz cos(psi/2) with
//! tan(psi/2) = r / (2 F) (psi: the angle at the focus between the axis and the point; the
//! normal of a paraboloid makes psi/2 with its axis). The reflected path changes by
//! 2 dn cos(psi/2) = 2 dz cos^2(psi/2), so the JPL half-path-length error is
//! h = dn cos(psi/2) = dz cos^2(psi/2): h <= dn everywhere, equal on the axis. Both RMS
//! values are reported; the normal one is the figure an antenna's "surface accuracy" usually
//! quotes, the half-path-length one is what the Ruze gain loss exp(-(4 pi h_rms / lambda)^2)
//! takes.
//!
//! The first-order normal distance is exact for points on the surface (0) and errs by
//! O(dz^2 / F) relative to dz otherwise: for the millimetre deviations of a net against
//! metres of focal length that is below 1e-3 of the value.

use nalgebra::{Matrix4, Vector4};
use serde::{Deserialize, Serialize};

/// A paraboloid of revolution with its axis along +z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paraboloid {
    /// Vertex [m].
    pub vertex: [f64; 3],
    /// Focal length F [m].
    pub focal_length: f64,
}

impl Paraboloid {
    /// Height of the surface above (x, y) [m].
    pub fn z(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.vertex[0], y - self.vertex[1]);
        self.vertex[2] + (dx * dx + dy * dy) / (4.0 * self.focal_length)
    }

    /// (1/(4F), 1/(4F^2)): the constants of [`Self::deviation`], taken once for many
    /// points by [`rms_against`] (a recorded run evaluates it twice per record sample).
    fn reciprocals(&self) -> (f64, f64) {
        let f = self.focal_length;
        (1.0 / (4.0 * f), 1.0 / (4.0 * f * f))
    }

    /// (normal distance, half-path-length error) of point p, signed (+: above) [m]:
    /// dz = z - z_p(x, y), cos^2(psi/2) = 1 / (1 + r^2 / (4 F^2)).
    pub fn deviation(&self, p: [f64; 3]) -> (f64, f64) {
        self.deviation_with(self.reciprocals(), p)
    }

    /// [`Self::deviation`] with its constants given (one division and one root per point).
    fn deviation_with(&self, (inv_4f, inv_4f2): (f64, f64), p: [f64; 3]) -> (f64, f64) {
        let (dx, dy) = (p[0] - self.vertex[0], p[1] - self.vertex[1]);
        let r2 = dx * dx + dy * dy;
        let dz = p[2] - (self.vertex[2] + r2 * inv_4f);
        let c2 = 1.0 / (1.0 + r2 * inv_4f2);
        (dz * c2.sqrt(), dz * c2)
    }

    /// The same paraboloid moved by `shift`.
    pub fn shifted(&self, shift: [f64; 3]) -> Paraboloid {
        Paraboloid {
            vertex: [
                self.vertex[0] + shift[0],
                self.vertex[1] + shift[1],
                self.vertex[2] + shift[2],
            ],
            focal_length: self.focal_length,
        }
    }
}

/// The surface figures of a set of nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceAccuracy {
    /// Nodes measured.
    pub nodes: usize,
    /// RMS normal distance to the design paraboloid [m].
    pub rms_design_m: f64,
    /// RMS half-path-length error against the design paraboloid [m].
    pub rms_design_half_path_m: f64,
    /// RMS normal distance to the best-fit paraboloid [m].
    pub rms_best_fit_m: f64,
    /// RMS half-path-length error against the best-fit paraboloid [m].
    pub rms_best_fit_half_path_m: f64,
    /// Focal length of the best-fit paraboloid [m].
    pub best_fit_focal_length_m: f64,
}

/// RMS of (normal, half-path) deviations of `points` from `surface`.
fn rms_against(surface: &Paraboloid, points: &[[f64; 3]]) -> (f64, f64) {
    let k = surface.reciprocals();
    let (mut sn, mut sh) = (0.0, 0.0);
    for p in points {
        let (n, h) = surface.deviation_with(k, *p);
        sn += n * n;
        sh += h * h;
    }
    let k = points.len().max(1) as f64;
    ((sn / k).sqrt(), (sh / k).sqrt())
}

/// The paraboloid with an axis parallel to z that fits `points` best in the axial
/// least-squares sense: z = a r^2 + b x + c y + d about `origin`'s (x, y), four parameters
/// (focal length 1/(4a), vertex height, and the lateral vertex shift, which also absorbs a
/// small tilt to first order). None when the points do not determine it (fewer than four,
/// collinear, or a flat fit).
pub fn best_fit(points: &[[f64; 3]], origin: [f64; 2]) -> Option<Paraboloid> {
    let mut ata = Matrix4::<f64>::zeros();
    let mut atz = Vector4::<f64>::zeros();
    for p in points {
        let (x, y) = (p[0] - origin[0], p[1] - origin[1]);
        let row = Vector4::new(x * x + y * y, x, y, 1.0);
        ata += row * row.transpose();
        atz += row * p[2];
    }
    let sol = ata.lu().solve(&atz)?;
    let (a, b, c, d) = (sol[0], sol[1], sol[2], sol[3]);
    if !(a.is_finite() && a.abs() > 0.0) {
        return None;
    }
    // a r^2 + b x + c y + d = a ((x + b/2a)^2 + (y + c/2a)^2) + d - (b^2 + c^2) / 4a.
    Some(Paraboloid {
        vertex: [
            origin[0] - b / (2.0 * a),
            origin[1] - c / (2.0 * a),
            d - (b * b + c * c) / (4.0 * a),
        ],
        focal_length: 1.0 / (4.0 * a),
    })
}

/// Surface accuracy of `points` against `design` and against their best fit.
pub fn surface_accuracy(design: &Paraboloid, points: &[[f64; 3]]) -> SurfaceAccuracy {
    let (rms_design_m, rms_design_half_path_m) = rms_against(design, points);
    let fit = best_fit(points, [design.vertex[0], design.vertex[1]]);
    let (rms_best_fit_m, rms_best_fit_half_path_m, f) = match fit {
        Some(p) => {
            let (n, h) = rms_against(&p, points);
            (n, h, p.focal_length)
        }
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    SurfaceAccuracy {
        nodes: points.len(),
        rms_design_m,
        rms_design_half_path_m,
        rms_best_fit_m,
        rms_best_fit_half_path_m,
        best_fit_focal_length_m: f,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> Paraboloid {
        Paraboloid {
            vertex: [0.3, -0.2, 1.5],
            focal_length: 2.0,
        }
    }

    /// A grid of points on `p` over a 3 m x 3 m aperture.
    fn on(p: &Paraboloid) -> Vec<[f64; 3]> {
        let mut pts = Vec::new();
        for i in 0..11 {
            for j in 0..11 {
                let (x, y) = (-1.5 + 0.3 * i as f64, -1.5 + 0.3 * j as f64);
                pts.push([x, y, p.z(x, y)]);
            }
        }
        pts
    }

    /// Unit normal of `p` at (x, y): (-dz/dx, -dz/dy, 1) normalised.
    fn normal(p: &Paraboloid, x: f64, y: f64) -> [f64; 3] {
        let gx = (x - p.vertex[0]) / (2.0 * p.focal_length);
        let gy = (y - p.vertex[1]) / (2.0 * p.focal_length);
        let n = (1.0 + gx * gx + gy * gy).sqrt();
        [-gx / n, -gy / n, 1.0 / n]
    }

    #[test]
    fn a_net_on_its_paraboloid_has_rms_zero() {
        let d = design();
        let s = surface_accuracy(&d, &on(&d));
        // Roundoff of z ~ 1 m values: 1e-15 m per node.
        assert!(s.rms_design_m < 1e-14, "{s:?}");
        assert!(s.rms_best_fit_m < 1e-12, "{s:?}");
        assert!((s.best_fit_focal_length_m - 2.0).abs() < 1e-10, "{s:?}");
    }

    #[test]
    fn a_normal_perturbation_gives_its_rms() {
        // Alternate +-1 mm along the exact normal: the RMS normal distance is 1 mm. The
        // first-order normal distance errs by O(dn^2 / F) = (1e-3)^2 / 2 = 5e-7 m at most
        // (curvature 1 / (2F) at the vertex, less elsewhere), so 1e-6 m bounds it.
        let d = design();
        let pts: Vec<[f64; 3]> = on(&d)
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let s = if i % 2 == 0 { 1e-3 } else { -1e-3 };
                let n = normal(&d, p[0], p[1]);
                [p[0] + s * n[0], p[1] + s * n[1], p[2] + s * n[2]]
            })
            .collect();
        let s = surface_accuracy(&d, &pts);
        assert!((s.rms_design_m - 1e-3).abs() < 1e-6, "{s:?}");
        // Half-path: dn cos(psi/2) per node, by hand: sqrt(mean(dn^2 c2)).
        let c2: f64 = pts
            .iter()
            .map(|p| {
                let (dx, dy) = (p[0] - d.vertex[0], p[1] - d.vertex[1]);
                1.0 / (1.0 + (dx * dx + dy * dy) / 16.0)
            })
            .sum::<f64>()
            / pts.len() as f64;
        assert!(
            (s.rms_design_half_path_m - 1e-3 * c2.sqrt()).abs() < 1e-6,
            "{s:?}"
        );
        assert!(s.rms_design_half_path_m < s.rms_design_m);
    }

    #[test]
    fn a_shifted_and_refocused_net_fits_exactly_but_misses_the_design() {
        // Points on a paraboloid with F = 2.1 m and the vertex 5 mm up: the best fit finds
        // it (RMS ~ 0), the design RMS equals the RMS of the axial offsets times cos(psi/2)
        // computed by hand.
        let d = design();
        let other = Paraboloid {
            vertex: [0.3, -0.2, 1.505],
            focal_length: 2.1,
        };
        let pts = on(&other);
        let s = surface_accuracy(&d, &pts);
        assert!(s.rms_best_fit_m < 1e-11, "{s:?}");
        assert!((s.best_fit_focal_length_m - 2.1).abs() < 1e-9, "{s:?}");
        let by_hand = (pts
            .iter()
            .map(|p| {
                let dz = p[2] - d.z(p[0], p[1]);
                let (dx, dy) = (p[0] - 0.3, p[1] + 0.2);
                dz * dz / (1.0 + (dx * dx + dy * dy) / 16.0)
            })
            .sum::<f64>()
            / pts.len() as f64)
            .sqrt();
        assert!((s.rms_design_m - by_hand).abs() < 1e-15, "{s:?}");
    }

    #[test]
    fn a_shift_moves_the_design_with_the_truss() {
        let d = design();
        let pts: Vec<[f64; 3]> = on(&d)
            .iter()
            .map(|p| [p[0] + 0.1, p[1], p[2] + 0.02])
            .collect();
        let s = surface_accuracy(&d.shifted([0.1, 0.0, 0.02]), &pts);
        assert!(s.rms_design_m < 1e-14, "{s:?}");
    }
}
