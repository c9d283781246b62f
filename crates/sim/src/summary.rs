//! A rig's summary for `touchdown rig check`: mass, centre of gravity,
//! inertias and mesh size, computed from the geometry (not from the FE
//! matrices; the tests check that the two agree).

use crate::assembly::ModelError;
use crate::mesh::Mesh;
use crate::rig::Rig;

/// Mass properties and mesh size of a rig's rotor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigSummary {
    /// Shaft length, m.
    pub length_m: f64,
    /// Mass of the shaft sections, kg.
    pub shaft_mass_kg: f64,
    /// Mass of the rigid disks, kg.
    pub disk_mass_kg: f64,
    /// Total rotor mass, kg.
    pub total_mass_kg: f64,
    /// Axial position of the centre of gravity, m.
    pub centre_of_gravity_z_m: f64,
    /// Polar moment of inertia about the spin axis, kg*m^2.
    pub polar_inertia_kg_m2: f64,
    /// Diametral (transverse) moment of inertia about the centre of gravity, kg*m^2.
    pub diametral_inertia_cg_kg_m2: f64,
    /// Number of FE nodes.
    pub node_count: usize,
    /// Number of FE elements.
    pub element_count: usize,
}

impl RigSummary {
    /// Summarises a rig (validating it and meshing it).
    ///
    /// A hollow cylinder of mass `m`, length `L`, diameters `d_o`, `d_i`
    /// has `I_p = m (d_o^2 + d_i^2) / 8` and, about its own centre,
    /// `I_d = m (d_o^2 + d_i^2) / 16 + m L^2 / 12`; parallel axes move
    /// `I_d` to the rotor's centre of gravity.
    pub fn of(rig: &Rig) -> Result<RigSummary, ModelError> {
        rig.validate()?;
        let mesh = Mesh::of_rig(rig)?;
        // (mass, z of centre, Ip, Id about own centre)
        let mut parts: Vec<(f64, f64, f64, f64)> = Vec::new();
        let mut shaft_mass_kg = 0.0;
        for s in &rig.shaft {
            let rho = rig.material_of(s).map_or(f64::NAN, |m| m.density_kg_m3);
            let (o, i) = (s.outer_diameter_m, s.inner_diameter_m);
            let l = s.z_end_m - s.z_start_m;
            let m = rho * std::f64::consts::PI * (o * o - i * i) / 4.0 * l;
            shaft_mass_kg += m;
            let d2 = o * o + i * i;
            parts.push((
                m,
                0.5 * (s.z_start_m + s.z_end_m),
                m * d2 / 8.0,
                m * d2 / 16.0 + m * l * l / 12.0,
            ));
        }
        let mut disk_mass_kg = 0.0;
        for d in &rig.disks {
            disk_mass_kg += d.mass_kg;
            parts.push((d.mass_kg, d.z_m, d.ip_kg_m2, d.id_kg_m2));
        }
        let total_mass_kg: f64 = parts.iter().map(|p| p.0).sum();
        let cg = parts.iter().map(|p| p.0 * p.1).sum::<f64>() / total_mass_kg;
        let polar: f64 = parts.iter().map(|p| p.2).sum();
        let diametral: f64 = parts
            .iter()
            .map(|p| p.3 + p.0 * (p.1 - cg) * (p.1 - cg))
            .sum();
        let (start, end) = rig.shaft_extent_m();
        Ok(RigSummary {
            length_m: end - start,
            shaft_mass_kg,
            disk_mass_kg,
            total_mass_kg,
            centre_of_gravity_z_m: cg,
            polar_inertia_kg_m2: polar,
            diametral_inertia_cg_kg_m2: diametral,
            node_count: mesh.node_count(),
            element_count: mesh.element_count(),
        })
    }
}
