//! Rigid disks lumped at a node.
//!
//! A thin rigid disk of mass `m`, diametral inertia `I_d` and polar inertia
//! `I_p` at a node with DOF `[x, y, theta_x, theta_y]` contributes
//! (Friswell, Penny, Garvey & Lees, *Dynamics of Rotating Machines* (2010),
//! ch. 5, the rigid disk; the equations of a spinning disk are
//! `I_d theta_x'' + Omega I_p theta_y' = M_x`, `I_d theta_y'' - Omega I_p theta_x' = M_y`):
//! ```text
//! M_d = diag(m, m, I_d, I_d)
//! G_d = [0 0  0    0 ]
//!       [0 0  0    0 ]
//!       [0 0  0   I_p]
//!       [0 0 -I_p  0 ]   (multiplied by Omega)
//! ```
//! A free spinning disk then nutates forward at `Omega I_p / I_d`, as a
//! torque-free symmetric top does.

use nalgebra::SMatrix;

/// A 4x4 nodal matrix in `[x, y, theta_x, theta_y]`.
pub type NodeMatrix = SMatrix<f64, 4, 4>;

/// A rigid disk's inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidDisk {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Polar moment of inertia, kg*m^2.
    pub ip_kg_m2: f64,
    /// Diametral moment of inertia about its centre, kg*m^2.
    pub id_kg_m2: f64,
}

impl RigidDisk {
    /// Nodal mass matrix `diag(m, m, I_d, I_d)`.
    pub fn mass(&self) -> NodeMatrix {
        NodeMatrix::from_diagonal(&nalgebra::Vector4::new(
            self.mass_kg,
            self.mass_kg,
            self.id_kg_m2,
            self.id_kg_m2,
        ))
    }

    /// Nodal gyroscopic matrix (multiply by `Omega`).
    pub fn gyroscopic(&self) -> NodeMatrix {
        let mut g = NodeMatrix::zeros();
        g[(2, 3)] = self.ip_kg_m2;
        g[(3, 2)] = -self.ip_kg_m2;
        g
    }
}
