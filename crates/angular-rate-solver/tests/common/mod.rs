//! Test helpers: geometries built with `try_new`, SPEC §2 readings written
//! independently of the solvers and of the sensor-model crate, and analytic
//! motions.
#![allow(dead_code)]

use abins_sensor_model::{ArrayGeometry, SensingElement};
use nalgebra::{Matrix3, Vector3};

/// Six radial sensors of SPEC §3: +x, +y, +z, −x, −y, −z at radius ρ.
pub fn six_radial(rho: f64) -> ArrayGeometry {
    let els = (0..6)
        .map(|i| {
            let mut e = Vector3::zeros();
            e[i % 3] = if i < 3 { 1.0 } else { -1.0 };
            SensingElement { position_m: e * rho, axis: e }
        })
        .collect();
    ArrayGeometry::try_new(els).unwrap()
}

/// Corners of a centred box with half-sizes (hx, hy, hz).
pub fn box_corners(hx: f64, hy: f64, hz: f64) -> Vec<Vector3<f64>> {
    let mut v = Vec::new();
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                v.push(Vector3::new(sx * hx, sy * hy, sz * hz));
            }
        }
    }
    v
}

/// One x, y, z triad at each position (3 elements per position).
pub fn triads(positions: &[Vector3<f64>]) -> ArrayGeometry {
    let mut els = Vec::new();
    for p in positions {
        for k in 0..3 {
            els.push(SensingElement { position_m: *p, axis: Vector3::ith(k, 1.0) });
        }
    }
    ArrayGeometry::try_new(els).unwrap()
}

/// Paper eq. 1 (SPEC §2), in the paper's own form:
/// `<w_O,e> + <ε×r,e> + <ω,r><ω,e> − |ω|²<r,e>`.
pub fn readings(g: &ArrayGeometry, f: &Vector3<f64>, w: &Vector3<f64>, eps: &Vector3<f64>) -> Vec<f64> {
    g.elements()
        .iter()
        .map(|el| {
            let (r, e) = (el.position_m, el.axis);
            f.dot(&e) + eps.cross(&r).dot(&e) + w.dot(&r) * w.dot(&e) - w.norm_squared() * r.dot(&e)
        })
        .collect()
}

/// Truth at one instant.
#[derive(Debug, Clone, Copy)]
pub struct Truth {
    pub f: Vector3<f64>,
    pub w: Vector3<f64>,
    pub eps: Vector3<f64>,
}

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Small, smooth linear acceleration of the centre in the (inertial) NED
/// frame, m/s².
fn accel_n(t: f64) -> Vector3<f64> {
    Vector3::new(0.5 * (0.7 * t).sin(), 0.3 * (0.5 * t).cos(), 0.2 * (1.3 * t).sin())
}

/// Specific force in body axes: `C_bn (a_n − g_n)`, gravity 9.81 down.
fn specific_force(c_nb: &Matrix3<f64>, t: f64) -> Vector3<f64> {
    c_nb.transpose() * (accel_n(t) - Vector3::new(0.0, 0.0, 9.81))
}

/// Spinning projectile: `C_nb = Rz(Ω t) Ry(θ₀) Rx(p t)` (precession Ω
/// about the vertical, spin p about body x, coning angle from θ₀). Body rate
/// `ω = (p − Ω sin θ₀, Ω cos θ₀ sin pt, Ω cos θ₀ cos pt)`.
pub struct Projectile {
    pub spin: f64,
    pub precession: f64,
    pub theta0: f64,
}

impl Projectile {
    pub fn attitude(&self, t: f64) -> Matrix3<f64> {
        rz(self.precession * t) * ry(self.theta0) * rx(self.spin * t)
    }
    pub fn truth(&self, t: f64) -> Truth {
        let (p, o) = (self.spin, self.precession);
        let (s0, c0) = self.theta0.sin_cos();
        let (sp, cp) = (p * t).sin_cos();
        Truth {
            f: specific_force(&self.attitude(t), t),
            w: Vector3::new(p - o * s0, o * c0 * sp, o * c0 * cp),
            eps: Vector3::new(0.0, o * c0 * p * cp, -o * c0 * p * sp),
        }
    }
}

/// Tumbling: `C_nb = Rz(a t) Ry(b t) Rx(c t)`. Body rate
/// `ω = (c − a sin bt, a cos bt sin ct + b cos ct, a cos bt cos ct − b sin ct)`.
pub struct Tumble {
    pub a: f64,
    pub b: f64,
    pub c: f64,
}

impl Tumble {
    pub fn attitude(&self, t: f64) -> Matrix3<f64> {
        rz(self.a * t) * ry(self.b * t) * rx(self.c * t)
    }
    pub fn truth(&self, t: f64) -> Truth {
        let (a, b, c) = (self.a, self.b, self.c);
        let (sb, cb) = (b * t).sin_cos();
        let (sc, cc) = (c * t).sin_cos();
        Truth {
            f: specific_force(&self.attitude(t), t),
            w: Vector3::new(c - a * sb, a * cb * sc + b * cc, a * cb * cc - b * sc),
            eps: Vector3::new(
                -a * b * cb,
                a * (-b * sb * sc + c * cb * cc) - b * c * sc,
                a * (-b * sb * cc - c * cb * sc) - b * c * cc,
            ),
        }
    }
}

/// Body rate from the attitude by central differences of `C_nb`
/// (`[ω]× = C_nbᵀ dC_nb/dt`), to check the analytic formulas.
pub fn numeric_rate(att: impl Fn(f64) -> Matrix3<f64>, t: f64) -> Vector3<f64> {
    let h = 1e-6;
    let dc = (att(t + h) - att(t - h)) / (2.0 * h);
    let s = att(t).transpose() * dc;
    Vector3::new(s[(2, 1)] - s[(1, 2)], s[(0, 2)] - s[(2, 0)], s[(1, 0)] - s[(0, 1)]) * 0.5
}

/// Oscillation about a fixed body axis `u` (a pendulum-like swing): angle
/// `θ₀ sin νt`, so `ω = θ₀ ν cos(νt) u` passes through zero — every
/// component at once — twice a period.
pub struct Swing {
    pub axis: Vector3<f64>,
    pub theta0: f64,
    pub nu: f64,
}

impl Swing {
    pub fn attitude(&self, t: f64) -> Matrix3<f64> {
        let u = self.axis.normalize();
        let a = self.theta0 * (self.nu * t).sin();
        nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_unchecked(u), a).into_inner()
    }
    pub fn truth(&self, t: f64) -> Truth {
        let u = self.axis.normalize();
        let (s, c) = (self.nu * t).sin_cos();
        Truth {
            f: specific_force(&self.attitude(t), t),
            w: u * (self.theta0 * self.nu * c),
            eps: u * (-self.theta0 * self.nu * self.nu * s),
        }
    }
}
