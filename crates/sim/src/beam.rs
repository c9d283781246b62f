//! The Timoshenko rotating shaft element: section properties and the element
//! mass, stiffness and gyroscopic matrices.
//!
//! # Degrees of freedom and sign convention
//!
//! Each node has four lateral DOF, in this order:
//! `[x, y, theta_x, theta_y]`: translations along `x` and `y` (m) and small
//! rotations of the cross-section about the `x` and `y` axes (rad,
//! right-handed). With `z` along the axis, a positive `theta_y` tilts the
//! section normal towards `+x` and a positive `theta_x` towards `-y`, so for
//! an Euler-Bernoulli beam `theta_y = dx/dz` and `theta_x = -dy/dz`. This is
//! the convention of Friswell, Penny, Garvey & Lees, *Dynamics of Rotating
//! Machines* (2010), ch. 5 (their `u, v, theta, psi`). Positive spin
//! `Omega` is about `+z`.
//!
//! An element has the eight DOF `[x1, y1, theta_x1, theta_y1, x2, y2,
//! theta_x2, theta_y2]`.
//!
//! # Derivation
//!
//! Internally each bending plane uses the classic planar beam DOF
//! `[w1, s1, w2, s2]` with `s` the section rotation in the sense of `dw/dz`:
//! in the `xz` plane `w = x`, `s = theta_y`; in the `yz` plane `w = y`,
//! `s = -theta_x`. The planar Timoshenko matrices with the shear parameter
//! `Phi = 12 E I / (kappa G A L^2)` are (Friswell et al. 2010, ch. 5, the
//! Timoshenko shaft element; Przemieniecki, *Theory of Matrix Structural Analysis* (1968), sec. 11.5;
//! Nelson, *J. Mech. Des.* 102 (1980) 793-803, in the `Phi` notation):
//!
//! Stiffness (bending and shear):
//! ```text
//! K = E I / ((1+Phi) L^3) *
//!     [ 12     6L          -12    6L        ]
//!     [ 6L     (4+Phi)L^2  -6L    (2-Phi)L^2]
//!     [ -12    -6L          12   -6L        ]
//!     [ 6L     (2-Phi)L^2  -6L    (4+Phi)L^2]
//! ```
//! Translational inertia, `M_T = rho A L / (840 (1+Phi)^2) * [m_ij]` with
//! `m11 = 312 + 588 Phi + 280 Phi^2`, `m12 = (44 + 77 Phi + 35 Phi^2) L`,
//! `m13 = 108 + 252 Phi + 140 Phi^2`, `m14 = -(26 + 63 Phi + 35 Phi^2) L`,
//! `m22 = (8 + 14 Phi + 7 Phi^2) L^2`, `m23 = -m14`,
//! `m24 = -(6 + 14 Phi + 7 Phi^2) L^2`, `m33 = m11`, `m34 = -m12`, `m44 = m22`.
//!
//! Rotary inertia, `M_R = rho I / (30 (1+Phi)^2 L) * [r_ij]` with
//! `r11 = 36`, `r12 = (3 - 15 Phi) L`, `r13 = -36`, `r14 = r12`,
//! `r22 = (4 + 5 Phi + 10 Phi^2) L^2`, `r23 = -r12`,
//! `r24 = (-1 - 5 Phi + 5 Phi^2) L^2`, `r33 = 36`, `r34 = -r12`, `r44 = r22`.
//!
//! Gyroscopic matrix: the kinetic energy of the spinning cross-sections
//! holds `Omega * rho J * integral(theta_x * d(theta_y)/dt) dz` with the
//! polar area moment `J = 2 I`; with the same interpolation as the rotary
//! inertia this gives, in planar DOF `[p_x; p_y]`,
//! ```text
//! G = [  0     2 M_R ]   (multiplied by Omega in  M q'' + Omega G q' + K q = 0)
//!     [ -2 M_R   0   ]
//! ```
//! (Friswell et al. 2010, ch. 5, where `G` is written in `u, v, theta, psi`
//! DOF; Nelson 1980). It is skew-symmetric.
//!
//! The shear coefficient `kappa` of a hollow circular section with diameter
//! ratio `m = d_i/d_o` is Cowper's (*J. Appl. Mech.* 33 (1966) 335-340),
//! as used by Friswell et al. (2010), ch. 5:
//! `kappa = 6 (1+nu)(1+m^2)^2 / ((7+6 nu)(1+m^2)^2 + (20+12 nu) m^2)`,
//! `6(1+nu)/(7+6nu)` for a solid section.

use nalgebra::{SMatrix, SMatrix as Mat};

/// An 8x8 element matrix in `[x1, y1, theta_x1, theta_y1, x2, y2, theta_x2, theta_y2]`.
pub type ElementMatrix = SMatrix<f64, 8, 8>;

/// Planar 4x4 matrix in `[w1, s1, w2, s2]`.
type Planar = Mat<f64, 4, 4>;

/// Element DOF of the `xz` plane `[x1, theta_y1, x2, theta_y2]` and their
/// signs relative to the planar `[w1, s1, w2, s2]`.
const XZ: [(usize, f64); 4] = [(0, 1.0), (3, 1.0), (4, 1.0), (7, 1.0)];
/// Element DOF of the `yz` plane `[y1, theta_x1, y2, theta_x2]`; `s = -theta_x`.
const YZ: [(usize, f64); 4] = [(1, 1.0), (2, -1.0), (5, 1.0), (6, -1.0)];

/// A uniform circular (solid or hollow) shaft cross-section and its material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamSection {
    /// Outer diameter, m.
    pub outer_diameter_m: f64,
    /// Inner diameter, m (0 for solid).
    pub inner_diameter_m: f64,
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus_pa: f64,
    /// Shear modulus, Pa.
    pub shear_modulus_pa: f64,
    /// Poisson's ratio (enters the shear coefficient only).
    pub poissons_ratio: f64,
}

impl BeamSection {
    /// Cross-section area `A = pi (d_o^2 - d_i^2) / 4`, m^2.
    pub fn area_m2(&self) -> f64 {
        let (o, i) = (self.outer_diameter_m, self.inner_diameter_m);
        std::f64::consts::PI * (o * o - i * i) / 4.0
    }

    /// Diametral second moment of area `I = pi (d_o^4 - d_i^4) / 64`, m^4.
    pub fn second_moment_m4(&self) -> f64 {
        let (o, i) = (self.outer_diameter_m, self.inner_diameter_m);
        std::f64::consts::PI * (o.powi(4) - i.powi(4)) / 64.0
    }

    /// Polar second moment of area `J = 2 I`, m^4.
    pub fn polar_moment_m4(&self) -> f64 {
        2.0 * self.second_moment_m4()
    }

    /// Mass per unit length `rho A`, kg/m.
    pub fn mass_per_length_kg_m(&self) -> f64 {
        self.density_kg_m3 * self.area_m2()
    }

    /// Cowper's shear coefficient for a hollow circular section (see module docs).
    pub fn shear_coefficient(&self) -> f64 {
        let nu = self.poissons_ratio;
        let m = self.inner_diameter_m / self.outer_diameter_m;
        let m2 = m * m;
        let a = (1.0 + m2) * (1.0 + m2);
        6.0 * (1.0 + nu) * a / ((7.0 + 6.0 * nu) * a + (20.0 + 12.0 * nu) * m2)
    }
}

/// A Timoshenko shaft element of one section and length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimoshenkoElement {
    /// The cross-section and material.
    pub section: BeamSection,
    /// Length, m.
    pub length_m: f64,
}

impl TimoshenkoElement {
    /// Shear deformation parameter `Phi = 12 E I / (kappa G A L^2)`.
    pub fn shear_parameter(&self) -> f64 {
        let s = &self.section;
        12.0 * s.youngs_modulus_pa * s.second_moment_m4()
            / (s.shear_coefficient() * s.shear_modulus_pa * s.area_m2() * self.length_m.powi(2))
    }

    fn planar_stiffness(&self) -> Planar {
        let l = self.length_m;
        let p = self.shear_parameter();
        let f = self.section.youngs_modulus_pa * self.section.second_moment_m4()
            / ((1.0 + p) * l.powi(3));
        let l2 = l * l;
        f * Planar::new(
            12.0,
            6.0 * l,
            -12.0,
            6.0 * l, //
            6.0 * l,
            (4.0 + p) * l2,
            -6.0 * l,
            (2.0 - p) * l2, //
            -12.0,
            -6.0 * l,
            12.0,
            -6.0 * l, //
            6.0 * l,
            (2.0 - p) * l2,
            -6.0 * l,
            (4.0 + p) * l2,
        )
    }

    fn planar_translational_mass(&self) -> Planar {
        let l = self.length_m;
        let p = self.shear_parameter();
        let f = self.section.mass_per_length_kg_m() * l / (840.0 * (1.0 + p).powi(2));
        let m11 = 312.0 + 588.0 * p + 280.0 * p * p;
        let m12 = (44.0 + 77.0 * p + 35.0 * p * p) * l;
        let m13 = 108.0 + 252.0 * p + 140.0 * p * p;
        let m14 = -(26.0 + 63.0 * p + 35.0 * p * p) * l;
        let m22 = (8.0 + 14.0 * p + 7.0 * p * p) * l * l;
        let m24 = -(6.0 + 14.0 * p + 7.0 * p * p) * l * l;
        f * Planar::new(
            m11, m12, m13, m14, //
            m12, m22, -m14, m24, //
            m13, -m14, m11, -m12, //
            m14, m24, -m12, m22,
        )
    }

    fn planar_rotary_mass(&self) -> Planar {
        let l = self.length_m;
        let p = self.shear_parameter();
        let f = self.section.density_kg_m3 * self.section.second_moment_m4()
            / (30.0 * (1.0 + p).powi(2) * l);
        let r12 = (3.0 - 15.0 * p) * l;
        let r22 = (4.0 + 5.0 * p + 10.0 * p * p) * l * l;
        let r24 = (-1.0 - 5.0 * p + 5.0 * p * p) * l * l;
        f * Planar::new(
            36.0, r12, -36.0, r12, //
            r12, r22, -r12, r24, //
            -36.0, -r12, 36.0, -r12, //
            r12, r24, -r12, r22,
        )
    }

    /// Stiffness matrix (bending with shear deformation), N/m, N, N*m.
    pub fn stiffness(&self) -> ElementMatrix {
        both_planes(&self.planar_stiffness())
    }

    /// Consistent mass matrix: translational plus rotary inertia.
    pub fn mass(&self) -> ElementMatrix {
        both_planes(&(self.planar_translational_mass() + self.planar_rotary_mass()))
    }

    /// Gyroscopic matrix `G` (multiply by the spin speed `Omega`, rad/s).
    pub fn gyroscopic(&self) -> ElementMatrix {
        let r = 2.0 * self.planar_rotary_mass();
        let mut g = ElementMatrix::zeros();
        for (a, &(ia, sa)) in XZ.iter().enumerate() {
            for (b, &(ib, sb)) in YZ.iter().enumerate() {
                g[(ia, ib)] += sa * sb * r[(a, b)];
            }
        }
        for (a, &(ia, sa)) in YZ.iter().enumerate() {
            for (b, &(ib, sb)) in XZ.iter().enumerate() {
                g[(ia, ib)] -= sa * sb * r[(a, b)];
            }
        }
        g
    }
}

/// Places the same planar matrix in the `xz` and `yz` planes.
fn both_planes(p: &Planar) -> ElementMatrix {
    let mut m = ElementMatrix::zeros();
    for plane in [XZ, YZ] {
        for (a, &(ia, sa)) in plane.iter().enumerate() {
            for (b, &(ib, sb)) in plane.iter().enumerate() {
                m[(ia, ib)] += sa * sb * p[(a, b)];
            }
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn steel(d_o: f64, d_i: f64) -> BeamSection {
        BeamSection {
            outer_diameter_m: d_o,
            inner_diameter_m: d_i,
            density_kg_m3: 7810.0,
            youngs_modulus_pa: 211e9,
            shear_modulus_pa: 81.2e9,
            poissons_ratio: 211.0 / (2.0 * 81.2) - 1.0,
        }
    }

    #[test]
    fn solid_shear_coefficient_is_cowpers() {
        let s = steel(0.03, 0.0);
        let nu = s.poissons_ratio;
        assert!((s.shear_coefficient() - 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)).abs() < 1e-15);
        // Thin-walled tube limit (m -> 1): 2(1+nu)/(4+3nu).
        let t = steel(0.03, 0.03 * (1.0 - 1e-9));
        assert!((t.shear_coefficient() - 2.0 * (1.0 + nu) / (4.0 + 3.0 * nu)).abs() < 1e-8);
    }

    #[test]
    fn matrices_are_symmetric_and_gyroscopic_skew() {
        let e = TimoshenkoElement {
            section: steel(0.05, 0.02),
            length_m: 0.07,
        };
        let (k, m, g) = (e.stiffness(), e.mass(), e.gyroscopic());
        assert!((k - k.transpose()).norm() <= 1e-12 * k.norm());
        assert!((m - m.transpose()).norm() <= 1e-12 * m.norm());
        assert!((g + g.transpose()).norm() <= 1e-12 * g.norm());
        assert!(g.norm() > 0.0);
    }

    #[test]
    fn rigid_motions_cost_no_strain_energy() {
        let e = TimoshenkoElement {
            section: steel(0.05, 0.0),
            length_m: 0.1,
        };
        let k = e.stiffness();
        let l = e.length_m;
        // x translation, y translation, tilt in xz (x = z, theta_y = 1),
        // tilt in yz (y = -z, theta_x = 1).
        let modes = [
            [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, l, 0.0, 0.0, 1.0],
            [0.0, 0.0, 1.0, 0.0, 0.0, -l, 1.0, 0.0],
        ];
        for r in modes {
            let v = nalgebra::SVector::<f64, 8>::from_row_slice(&r);
            assert!((k * v).norm() <= 1e-9 * k.norm(), "{r:?}");
        }
    }
}
