//! Truncated Taylor series in time ("jets") for exact derivatives.
//!
//! A [`Jet`] holds the first [`ORDER`]` + 1` Taylor coefficients
//! `c_k = f⁽ᵏ⁾(t₀) / k!` of a smooth function of time around one instant.
//! Arithmetic and the elementary functions propagate all coefficients
//! exactly (up to rounding), so a scenario writes its motion once as a
//! closed-form function of the time jet and every derivative the
//! navigation equations need comes out consistent, without finite
//! differences.
//!
//! Taylor coefficients (rather than plain derivatives) are stored because
//! products are then a Cauchy convolution and the elementary functions
//! have short recurrences (Griewank & Walther, *Evaluating Derivatives*,
//! 2nd ed., §13.2).
//!
//! Validity: every operation keeps all orders valid except
//! [`Jet::derivative`], which loses the highest one. Callers track how many
//! differentiations a quantity has been through (see `trajectory.rs`).

// The recurrences below are index arithmetic on coefficient arrays
// (c[k], u[j] w[k-j]); iterator forms would hide the formulas.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Highest derivative order carried. Four is what the chain needs:
/// position (0..4) → velocity (0..3) → heading from velocity (0..3) →
/// roll from heading rate (0..2) → attitude (0..2) → body rate (0..1) →
/// angular acceleration (0).
pub(crate) const ORDER: usize = 4;
const N: usize = ORDER + 1;

/// Truncated Taylor series of a scalar function of time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Jet {
    c: [f64; N],
}

impl Jet {
    /// A constant (all derivatives zero).
    #[inline]
    pub(crate) fn constant(value: f64) -> Self {
        let mut c = [0.0; N];
        c[0] = value;
        Jet { c }
    }

    /// The independent variable itself at `t0`: value `t0`, rate 1.
    #[inline]
    pub(crate) fn variable(t0: f64) -> Self {
        let mut c = [0.0; N];
        c[0] = t0;
        c[1] = 1.0;
        Jet { c }
    }

    /// Builds a jet from its derivatives `f, f', f'', …` (not Taylor
    /// coefficients). Used by tests.
    #[cfg(test)]
    pub(crate) fn from_derivatives(d: [f64; N]) -> Self {
        let mut c = d;
        let mut fact = 1.0;
        for (k, ck) in c.iter_mut().enumerate().skip(1) {
            fact *= k as f64;
            *ck /= fact;
        }
        Jet { c }
    }

    /// Value `f(t₀)`.
    #[inline]
    pub(crate) fn value(&self) -> f64 {
        self.c[0]
    }

    /// The `k`-th time derivative `f⁽ᵏ⁾(t₀)`, `k ≤ ORDER`.
    #[inline]
    pub(crate) fn deriv(&self, k: usize) -> f64 {
        let mut fact = 1.0;
        for j in 2..=k {
            fact *= j as f64;
        }
        self.c[k] * fact
    }

    /// The time derivative as a jet. Its highest coefficient is unknown
    /// (set to zero), so the result is valid to one order less.
    #[inline]
    pub(crate) fn derivative(&self) -> Self {
        let mut c = [0.0; N];
        for k in 0..ORDER {
            c[k] = (k + 1) as f64 * self.c[k + 1];
        }
        Jet { c }
    }

    /// `sin` and `cos` together (they share one recurrence).
    #[inline]
    pub(crate) fn sin_cos(self) -> (Self, Self) {
        let u = &self.c;
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        (s[0], c[0]) = u[0].sin_cos();
        // s' = c u', c' = -s u'  =>  k s_k = Σ_{j=1..k} j u_j c_{k-j}.
        for k in 1..N {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ju = j as f64 * u[j];
                ss += ju * c[k - j];
                cc -= ju * s[k - j];
            }
            s[k] = ss / k as f64;
            c[k] = cc / k as f64;
        }
        (Jet { c: s }, Jet { c })
    }

    /// `sin`.
    #[inline]
    pub(crate) fn sin(self) -> Self {
        self.sin_cos().0
    }

    /// `cos`.
    #[inline]
    pub(crate) fn cos(self) -> Self {
        self.sin_cos().1
    }

    /// `tan = sin / cos`.
    #[inline]
    pub(crate) fn tan(self) -> Self {
        let (s, c) = self.sin_cos();
        s / c
    }

    /// `exp`.
    #[inline]
    pub(crate) fn exp(self) -> Self {
        let u = &self.c;
        let mut e = [0.0; N];
        e[0] = u[0].exp();
        // e' = e u'  =>  k e_k = Σ_{j=1..k} j u_j e_{k-j}.
        for k in 1..N {
            let mut acc = 0.0;
            for j in 1..=k {
                acc += j as f64 * u[j] * e[k - j];
            }
            e[k] = acc / k as f64;
        }
        Jet { c: e }
    }

    /// Square root (the value must be positive for finite derivatives).
    #[inline]
    pub(crate) fn sqrt(self) -> Self {
        let u = &self.c;
        let mut w = [0.0; N];
        w[0] = u[0].sqrt();
        // w² = u  =>  2 w_0 w_k = u_k − Σ_{j=1..k-1} w_j w_{k-j}.
        let inv = 0.5 / w[0];
        for k in 1..N {
            let mut acc = u[k];
            for j in 1..k {
                acc -= w[j] * w[k - j];
            }
            w[k] = acc * inv;
        }
        Jet { c: w }
    }

    /// Four-quadrant `atan2(self, x)` (self is the `y` argument). The value
    /// comes from `f64::atan2`; derivatives from
    /// `θ' = (x y' − y x') / (x² + y²)`, which is smooth wherever
    /// `(x, y) ≠ 0`, so there is no branch trouble at `x = 0`.
    #[inline]
    pub(crate) fn atan2(self, x: Jet) -> Self {
        let y = self;
        let rate = (x * y.derivative() - y * x.derivative()) / (x * x + y * y);
        let mut c = [0.0; N];
        c[0] = y.c[0].atan2(x.c[0]);
        // Integrate the rate series: θ_{k+1} = r_k / (k + 1). Only
        // r_0..r_{ORDER-1} are used, which are all valid.
        for k in 0..ORDER {
            c[k + 1] = rate.c[k] / (k + 1) as f64;
        }
        Jet { c }
    }

    /// `hypot(self, other) = √(self² + other²)` (non-zero for finite
    /// derivatives).
    #[inline]
    pub(crate) fn hypot(self, other: Jet) -> Self {
        (self * self + other * other).sqrt()
    }

    /// `atan` of the value (used for the bank angle).
    #[inline]
    pub(crate) fn atan(self) -> Self {
        self.atan2(Jet::constant(1.0))
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(mut self, rhs: Jet) -> Jet {
        for k in 0..N {
            self.c[k] += rhs.c[k];
        }
        self
    }
}

impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(mut self, rhs: Jet) -> Jet {
        for k in 0..N {
            self.c[k] -= rhs.c[k];
        }
        self
    }
}

impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(mut self) -> Jet {
        for k in 0..N {
            self.c[k] = -self.c[k];
        }
        self
    }
}

impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, rhs: Jet) -> Jet {
        let (a, b) = (&self.c, &rhs.c);
        let mut c = [0.0; N];
        for k in 0..N {
            let mut acc = 0.0;
            for j in 0..=k {
                acc += a[j] * b[k - j];
            }
            c[k] = acc;
        }
        Jet { c }
    }
}

impl Div for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, rhs: Jet) -> Jet {
        let (u, v) = (&self.c, &rhs.c);
        let mut w = [0.0; N];
        // w v = u  =>  v_0 w_k = u_k − Σ_{j=1..k} v_j w_{k-j}.
        for k in 0..N {
            let mut acc = u[k];
            for j in 1..=k {
                acc -= v[j] * w[k - j];
            }
            w[k] = acc / v[0];
        }
        Jet { c: w }
    }
}

impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(mut self, rhs: f64) -> Jet {
        self.c[0] += rhs;
        self
    }
}

impl Sub<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn sub(mut self, rhs: f64) -> Jet {
        self.c[0] -= rhs;
        self
    }
}

impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(mut self, rhs: f64) -> Jet {
        for k in 0..N {
            self.c[k] *= rhs;
        }
        self
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn mul(self, rhs: Jet) -> Jet {
        rhs * self
    }
}

impl Div<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn div(self, rhs: f64) -> Jet {
        self * (1.0 / rhs)
    }
}

/// A 3-vector of jets.
pub(crate) type JVec3 = [Jet; 3];

/// `a × b` for jet vectors.
#[inline]
pub(crate) fn cross(a: &JVec3, b: &JVec3) -> JVec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// A quaternion `w + x i + y j + z k` with jet components (Hamilton
/// convention, as nalgebra).
#[derive(Debug, Clone, Copy)]
pub(crate) struct JQuat {
    pub(crate) w: Jet,
    pub(crate) x: Jet,
    pub(crate) y: Jet,
    pub(crate) z: Jet,
}

impl JQuat {
    /// Rotation by `angle` about body x: `(cos a/2, sin a/2, 0, 0)`.
    #[inline]
    pub(crate) fn rot_x(angle: Jet) -> Self {
        let (s, c) = (angle * 0.5).sin_cos();
        let z = Jet::constant(0.0);
        JQuat { w: c, x: s, y: z, z }
    }

    /// Rotation by `angle` about y.
    #[inline]
    pub(crate) fn rot_y(angle: Jet) -> Self {
        let (s, c) = (angle * 0.5).sin_cos();
        let z = Jet::constant(0.0);
        JQuat { w: c, x: z, y: s, z }
    }

    /// Rotation by `angle` about z.
    #[inline]
    pub(crate) fn rot_z(angle: Jet) -> Self {
        let (s, c) = (angle * 0.5).sin_cos();
        let z = Jet::constant(0.0);
        JQuat { w: c, x: z, y: z, z: s }
    }

    /// `C_b^n = Rz(ψ) Ry(θ) Rx(φ)` as `q_z ⊗ q_y ⊗ q_x` (DEVELOPERS.md
    /// convention).
    #[inline]
    pub(crate) fn from_euler(roll: Jet, pitch: Jet, heading: Jet) -> Self {
        JQuat::rot_z(heading).mul(&JQuat::rot_y(pitch)).mul(&JQuat::rot_x(roll))
    }

    /// A constant quaternion.
    #[inline]
    pub(crate) fn constant(q: &nalgebra::UnitQuaternion<f64>) -> Self {
        JQuat { w: Jet::constant(q.w), x: Jet::constant(q.i), y: Jet::constant(q.j), z: Jet::constant(q.k) }
    }

    /// Hamilton product `self ⊗ r`.
    #[inline]
    pub(crate) fn mul(&self, r: &JQuat) -> JQuat {
        let a = self;
        JQuat {
            w: a.w * r.w - a.x * r.x - a.y * r.y - a.z * r.z,
            x: a.w * r.x + a.x * r.w + a.y * r.z - a.z * r.y,
            y: a.w * r.y - a.x * r.z + a.y * r.w + a.z * r.x,
            z: a.w * r.z + a.x * r.y - a.y * r.x + a.z * r.w,
        }
    }

    /// Conjugate.
    #[inline]
    pub(crate) fn conj(&self) -> JQuat {
        JQuat { w: self.w, x: -self.x, y: -self.y, z: -self.z }
    }

    /// Component-wise time derivative (one order less valid).
    #[inline]
    pub(crate) fn derivative(&self) -> JQuat {
        JQuat { w: self.w.derivative(), x: self.x.derivative(), y: self.y.derivative(), z: self.z.derivative() }
    }

    /// Body rate relative to the reference frame, `ω^b = 2 vec(q* ⊗ q̇)`,
    /// valid for a unit quaternion (one order less valid than `self`).
    #[inline]
    pub(crate) fn body_rate(&self) -> JVec3 {
        let p = self.conj().mul(&self.derivative());
        [p.x * 2.0, p.y * 2.0, p.z * 2.0]
    }

    /// `C_b^n` applied transposed: the body-frame components of the
    /// reference-frame vector `v` (`q* ⊗ v ⊗ q`).
    #[inline]
    pub(crate) fn rotate_inverse(&self, v: &JVec3) -> JVec3 {
        let (w, x, y, z) = (self.w, self.x, self.y, self.z);
        // Rows of C_b^n become columns; unit norm holds to all orders
        // because each factor satisfies sin² + cos² = 1 as a series.
        let xx = x * x;
        let yy = y * y;
        let zz = z * z;
        let xy = x * y;
        let xz = x * z;
        let yz = y * z;
        let wx = w * x;
        let wy = w * y;
        let wz = w * z;
        let one = Jet::constant(1.0);
        let c00 = one - (yy + zz) * 2.0;
        let c01 = (xy - wz) * 2.0;
        let c02 = (xz + wy) * 2.0;
        let c10 = (xy + wz) * 2.0;
        let c11 = one - (xx + zz) * 2.0;
        let c12 = (yz - wx) * 2.0;
        let c20 = (xz - wy) * 2.0;
        let c21 = (yz + wx) * 2.0;
        let c22 = one - (xx + yy) * 2.0;
        [
            c00 * v[0] + c10 * v[1] + c20 * v[2],
            c01 * v[0] + c11 * v[1] + c21 * v[2],
            c02 * v[0] + c12 * v[1] + c22 * v[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn assert_derivs(j: Jet, expected: [f64; N], tol: f64) {
        for (k, e) in expected.iter().enumerate() {
            assert_relative_eq!(j.deriv(k), *e, epsilon = tol, max_relative = tol);
        }
    }

    // Known closed-form derivatives of elementary functions of u = a t + b.
    #[test]
    fn val_jet_sin_cos_exp_of_linear() {
        let (a, b, t) = (1.7, 0.3, 0.45);
        let u = Jet::variable(t) * a + b;
        let x = a * t + b;
        let (s, c) = (x.sin(), x.cos());
        assert_derivs(u.sin(), [s, a * c, -a * a * s, -a.powi(3) * c, a.powi(4) * s], 1e-14);
        assert_derivs(u.cos(), [c, -a * s, -a * a * c, a.powi(3) * s, a.powi(4) * c], 1e-14);
        let e = x.exp();
        assert_derivs(u.exp(), [e, a * e, a * a * e, a.powi(3) * e, a.powi(4) * e], 1e-14);
    }

    #[test]
    fn val_jet_sqrt_div_tan() {
        // sqrt(t) at t = 2: t^(1/2), 1/2 t^(-1/2), -1/4 t^(-3/2), 3/8 t^(-5/2), -15/16 t^(-7/2).
        let t = 2.0f64;
        let j = Jet::variable(t).sqrt();
        assert_derivs(
            j,
            [t.sqrt(), 0.5 / t.sqrt(), -0.25 * t.powf(-1.5), 0.375 * t.powf(-2.5), -15.0 / 16.0 * t.powf(-3.5)],
            1e-14,
        );
        // 1/t: (-1)^k k! t^-(k+1).
        let r = Jet::constant(1.0) / Jet::variable(t);
        assert_derivs(r, [0.5, -0.25, 2.0 / 8.0, -6.0 / 16.0, 24.0 / 32.0], 1e-14);
        // tan: t' = 1 + T², t'' = 2T(1+T²), t''' = (1+T²)(2+6T²),
        // t'''' = (1+T²)(16T + 24T³).
        let x = 0.6f64;
        let tt = x.tan();
        let s = 1.0 + tt * tt;
        assert_derivs(
            Jet::variable(x).tan(),
            [tt, s, 2.0 * tt * s, s * (2.0 + 6.0 * tt * tt), s * (16.0 * tt + 24.0 * tt.powi(3))],
            1e-13,
        );
    }

    #[test]
    fn val_jet_atan2_on_a_circle() {
        // (cos ωt, sin ωt) has angle ωt in every quadrant, including x = 0.
        let w = 2.3;
        for t in [0.1, 0.683, 1.3, 2.0, 2.9, -1.0] {
            let tj = Jet::variable(t) * w;
            let (s, c) = tj.sin_cos();
            let ang = (s * 3.0).atan2(c * 3.0);
            let wrapped = (w * t).sin().atan2((w * t).cos());
            assert_derivs(ang, [wrapped, w, 0.0, 0.0, 0.0], 1e-13);
        }
        // atan(t): 1/(1+t²), -2t/(1+t²)², (6t²-2)/(1+t²)³, 24t(1-t²)/(1+t²)⁴.
        let t = 0.7f64;
        let d = 1.0 + t * t;
        assert_derivs(
            Jet::variable(t).atan(),
            [
                t.atan(),
                1.0 / d,
                -2.0 * t / d.powi(2),
                (6.0 * t * t - 2.0) / d.powi(3),
                24.0 * t * (1.0 - t * t) / d.powi(4),
            ],
            1e-13,
        );
    }

    #[test]
    fn val_jet_product_rule_and_derivative() {
        // t³ · t² = t⁵ ; derivatives at t: t⁵, 5t⁴, 20t³, 60t², 120t.
        let t = 1.3f64;
        let v = Jet::variable(t);
        let p = v * v * v * (v * v);
        assert_derivs(p, [t.powi(5), 5.0 * t.powi(4), 20.0 * t.powi(3), 60.0 * t * t, 120.0 * t], 1e-13);
        let d = p.derivative();
        for k in 0..ORDER {
            assert_relative_eq!(d.deriv(k), p.deriv(k + 1), max_relative = 1e-14);
        }
        let f = Jet::from_derivatives([1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_derivs(f, [1.0, 2.0, 3.0, 4.0, 5.0], 1e-15);
    }

    #[test]
    fn val_jet_quaternion_matches_nalgebra_euler() {
        let (r, p, h) = (0.3, -0.4, 2.5);
        let q = JQuat::from_euler(Jet::constant(r), Jet::constant(p), Jet::constant(h));
        let n = nalgebra::UnitQuaternion::from_euler_angles(r, p, h);
        assert_relative_eq!(q.w.value(), n.w, epsilon = 1e-15);
        assert_relative_eq!(q.x.value(), n.i, epsilon = 1e-15);
        assert_relative_eq!(q.y.value(), n.j, epsilon = 1e-15);
        assert_relative_eq!(q.z.value(), n.k, epsilon = 1e-15);
        let v = nalgebra::Vector3::new(1.0, -2.0, 0.5);
        let vb = q.rotate_inverse(&[Jet::constant(v.x), Jet::constant(v.y), Jet::constant(v.z)]);
        let e = n.inverse_transform_vector(&v);
        for i in 0..3 {
            assert_relative_eq!(vb[i].value(), e[i], epsilon = 1e-15);
        }
        // Constant-rate spin about x has body rate (ω, 0, 0) exactly.
        let spin = JQuat::rot_x(Jet::variable(0.7) * 5.0);
        let w = spin.body_rate();
        assert_relative_eq!(w[0].value(), 5.0, epsilon = 1e-15);
        assert_relative_eq!(w[1].value(), 0.0, epsilon = 1e-15);
        assert_relative_eq!(w[0].deriv(1), 0.0, epsilon = 1e-14);
    }
}
