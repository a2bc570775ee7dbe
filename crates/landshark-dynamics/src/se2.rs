//! SE(2) bookkeeping: body velocities and the fibre coordinates `(x, y, theta)`.

/// Body velocity `xi = T L_{g^-1} g_dot` (eq. 17) from the spatial group
/// velocity `(x_dot, y_dot, theta_dot)` at heading `theta`.
#[inline]
pub fn body_from_spatial(theta: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = crate::angles::sin_cos(theta);
    [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]]
}

/// Spatial group velocity from the body velocity `xi` (the reconstruction
/// `g_dot = g xi`).
#[inline]
pub fn spatial_from_body(theta: f64, xi: [f64; 3]) -> [f64; 3] {
    let (s, c) = crate::angles::sin_cos(theta);
    [c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]]
}

/// Time derivative of the body velocity given the spatial accelerations:
/// `d/dt (R(theta)^T v) = R^T a - theta_dot J R^T v`.
#[inline]
pub fn body_acceleration(theta: f64, v: [f64; 3], a: [f64; 3]) -> [f64; 3] {
    let (s, c) = crate::angles::sin_cos(theta);
    let (xi0, xi1) = (c * v[0] + s * v[1], -s * v[0] + c * v[1]);
    let (a0, a1) = (c * a[0] + s * a[1], -s * a[0] + c * a[1]);
    [a0 + v[2] * xi1, a1 - v[2] * xi0, a[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip() {
        let v = [0.3, -1.2, 0.7];
        let xi = body_from_spatial(0.9, v);
        let w = spatial_from_body(0.9, xi);
        for i in 0..3 {
            assert!((v[i] - w[i]).abs() < 1e-15);
        }
    }

    #[test]
    fn body_acceleration_matches_finite_difference() {
        // theta(t) = 0.4 + 0.8 t, v(t) = (cos t, t^2, 0.8)
        let at = |t: f64| (0.4 + 0.8 * t, [t.cos(), t * t, 0.8]);
        let (t, h) = (0.6, 1e-6);
        let (tm, vm) = at(t - h);
        let (tp, vp) = at(t + h);
        let (th, v) = at(t);
        let a = [-t.sin(), 2.0 * t, 0.0];
        let got = body_acceleration(th, v, a);
        let xm = body_from_spatial(tm, vm);
        let xp = body_from_spatial(tp, vp);
        for i in 0..3 {
            assert!(((xp[i] - xm[i]) / (2.0 * h) - got[i]).abs() < 1e-8);
        }
    }
}
