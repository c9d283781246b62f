//! The finite-element mesh of the shaft: node positions and elements.
//!
//! Nodes are placed at every section boundary and at every named plane
//! (disks, AMBs, sensors, backup bearings, linear bearings, unbalance);
//! positions closer than [`NODE_TOLERANCE_M`] share a node. Each interval
//! between consecutive required nodes is then split into the fewest equal
//! elements no longer than the maximum element length. Every element lies in
//! exactly one shaft section, since section boundaries are nodes.

use crate::limits::{count_text, dof_of, human_bytes, MAX_ELEMENTS};
use crate::rig::Rig;

/// Positions closer than this share one node, m.
pub const NODE_TOLERANCE_M: f64 = 1e-6;

/// Why a mesh could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// No sections, or a section of zero or negative length.
    #[error("shaft section {0} has no positive length")]
    BadSection(usize),
    /// Sections do not join up.
    #[error("shaft sections {0} and {1} are not contiguous")]
    Gap(usize, usize),
    /// The maximum element length is not a positive number.
    #[error("maximum element length must be > 0, got {0}")]
    BadMaxLength(f64),
    /// A plane is not on the shaft.
    #[error("plane at z = {0} m is off the shaft")]
    PlaneOffShaft(f64),
    /// The shaft has no sections.
    #[error("the shaft has no sections")]
    Empty,
    /// More elements than [`MAX_ELEMENTS`] (refused before any is made).
    #[error(
        "a maximum element length of {max_element_length_m:e} m makes {} elements of the {shaft_length_m} m shaft ({} DOF, {} per dense model matrix), more than the {MAX_ELEMENTS} elements ({} DOF) a model may have: give at least {:.3e} m",
        count_text(*elements),
        count_text(dof_of(*elements)),
        human_bytes(8.0 * dof_of(*elements) * dof_of(*elements)),
        dof_of(MAX_ELEMENTS as f64),
        shaft_length_m / MAX_ELEMENTS.saturating_sub(*intervals).max(1) as f64
    )]
    TooManyElements {
        /// Elements the mesh would have.
        elements: f64,
        /// The maximum element length asked for, m.
        max_element_length_m: f64,
        /// The shaft's length, m.
        shaft_length_m: f64,
        /// Intervals between the nodes the geometry requires (each may
        /// round its elements up by one).
        intervals: usize,
    },
}

/// One beam element between nodes `left_node` and `left_node + 1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshElement {
    /// Index of the left node; the right node is `left_node + 1`.
    pub left_node: usize,
    /// Index of the shaft section the element belongs to.
    pub section: usize,
    /// Element length, m.
    pub length_m: f64,
}

/// Node positions (increasing `z`) and the elements between them.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Axial position of each node, m, strictly increasing.
    pub nodes_z_m: Vec<f64>,
    /// Elements, element `e` joins nodes `e` and `e + 1`.
    pub elements: Vec<MeshElement>,
}

impl Mesh {
    /// Builds a mesh from section extents `(z_start, z_end)` (contiguous, in
    /// order), the plane positions that need a node, and the maximum element
    /// length.
    pub fn new(
        sections_m: &[(f64, f64)],
        planes_z_m: &[f64],
        max_element_length_m: f64,
    ) -> Result<Mesh, MeshError> {
        let merged = required_nodes(sections_m, planes_z_m, max_element_length_m)?;
        // Count first: a tiny element length must be refused before the
        // nodes are allocated.
        let split = |a: f64, b: f64| {
            ((b - a) / max_element_length_m * (1.0 - 1e-12))
                .ceil()
                .max(1.0)
        };
        let elements: f64 = merged.windows(2).map(|w| split(w[0], w[1])).sum();
        if elements > MAX_ELEMENTS as f64 {
            return Err(MeshError::TooManyElements {
                elements,
                max_element_length_m,
                shaft_length_m: merged[merged.len() - 1] - merged[0],
                intervals: merged.len() - 1,
            });
        }
        let mut nodes = vec![merged[0]];
        for w in merged.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = split(a, b) as usize;
            for k in 1..n {
                nodes.push(a + (b - a) * k as f64 / n as f64);
            }
            nodes.push(b);
        }

        let mut elements = Vec::with_capacity(nodes.len() - 1);
        let mut section = 0;
        for e in 0..nodes.len() - 1 {
            let mid = 0.5 * (nodes[e] + nodes[e + 1]);
            while section + 1 < sections_m.len() && mid > sections_m[section].1 {
                section += 1;
            }
            elements.push(MeshElement {
                left_node: e,
                section,
                length_m: nodes[e + 1] - nodes[e],
            });
        }
        Ok(Mesh {
            nodes_z_m: nodes,
            elements,
        })
    }

    /// The mesh of a rig (nodes at section boundaries and every named plane).
    pub fn of_rig(rig: &Rig) -> Result<Mesh, MeshError> {
        let sections: Vec<(f64, f64)> =
            rig.shaft.iter().map(|s| (s.z_start_m, s.z_end_m)).collect();
        Mesh::new(
            &sections,
            &rig.plane_positions_m(),
            rig.mesh.max_element_length_m,
        )
    }

    /// Number of nodes.
    pub fn node_count(&self) -> usize {
        self.nodes_z_m.len()
    }

    /// Number of elements.
    pub fn element_count(&self) -> usize {
        self.elements.len()
    }

    /// The node at axial position `z` (within [`NODE_TOLERANCE_M`]), if any.
    pub fn node_at(&self, z_m: f64) -> Option<usize> {
        let i = self
            .nodes_z_m
            .partition_point(|&n| n < z_m - NODE_TOLERANCE_M);
        (i < self.nodes_z_m.len() && (self.nodes_z_m[i] - z_m).abs() <= NODE_TOLERANCE_M)
            .then_some(i)
    }
}

/// The nodes the geometry requires (section boundaries and planes, merged
/// within [`NODE_TOLERANCE_M`]), in increasing `z`, after checking the
/// sections, the planes and the element length.
fn required_nodes(
    sections_m: &[(f64, f64)],
    planes_z_m: &[f64],
    max_element_length_m: f64,
) -> Result<Vec<f64>, MeshError> {
    if sections_m.is_empty() {
        return Err(MeshError::Empty);
    }
    if !(max_element_length_m > 0.0 && max_element_length_m.is_finite()) {
        return Err(MeshError::BadMaxLength(max_element_length_m));
    }
    for (i, &(a, b)) in sections_m.iter().enumerate() {
        if b - a <= NODE_TOLERANCE_M || (b - a).is_nan() {
            return Err(MeshError::BadSection(i));
        }
        if i > 0 && (a - sections_m[i - 1].1).abs() > NODE_TOLERANCE_M {
            return Err(MeshError::Gap(i - 1, i));
        }
    }
    let start = sections_m[0].0;
    let end = sections_m[sections_m.len() - 1].1;

    // Required nodes: section boundaries, then planes snapped onto them.
    let mut required: Vec<f64> = Vec::with_capacity(sections_m.len() + 1 + planes_z_m.len());
    required.push(start);
    required.extend(sections_m.iter().map(|s| s.1));
    for &z in planes_z_m {
        if !(z >= start - NODE_TOLERANCE_M && z <= end + NODE_TOLERANCE_M) {
            return Err(MeshError::PlaneOffShaft(z));
        }
        required.push(z.clamp(start, end));
    }
    required.sort_by(f64::total_cmp);
    let mut merged: Vec<f64> = Vec::with_capacity(required.len());
    for z in required {
        match merged.last() {
            Some(&last) if z - last <= NODE_TOLERANCE_M => {}
            _ => merged.push(z),
        }
    }

    Ok(merged)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_and_boundaries_are_nodes_and_elements_respect_max_length() {
        let mesh = Mesh::new(&[(0.0, 0.3), (0.3, 0.7)], &[0.1, 0.1, 0.35, 0.7], 0.04).unwrap();
        for z in [0.0, 0.1, 0.3, 0.35, 0.7] {
            assert!(mesh.node_at(z).is_some(), "no node at {z}");
        }
        assert!(mesh.elements.iter().all(|e| e.length_m <= 0.04 + 1e-12));
        // 0-0.1: 3, 0.1-0.3: 5, 0.3-0.35: 2, 0.35-0.7: 9
        assert_eq!(mesh.element_count(), 3 + 5 + 2 + 9);
        assert_eq!(mesh.node_count(), mesh.element_count() + 1);
        for e in &mesh.elements {
            let mid = mesh.nodes_z_m[e.left_node] + 0.5 * e.length_m;
            assert_eq!(e.section, usize::from(mid > 0.3));
        }
        assert_eq!(mesh.node_at(0.2), None);
    }

    #[test]
    fn exact_multiple_of_max_length_gives_no_extra_element() {
        let mesh = Mesh::new(&[(0.0, 1.0)], &[], 0.1).unwrap();
        assert_eq!(mesh.element_count(), 10);
    }
}
