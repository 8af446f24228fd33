//! Blend shapes (morph targets): each target moves some vertices by its deltas, and a
//! weighted sum of targets moves the mesh,
//!
//! `v = v₀ + Σ_t w_t Δv_t`,  `n = normalize(n₀ + Σ_t w_t Δn_t)`,
//!
//! before skinning, as glTF orders them (morph first, then skin). A face rig's targets
//! each move a few percent of the vertices: each is stored sparsely (the vertices it
//! moves, their deltas), and targets whose weight is 0 cost nothing.
//!
//! As the skinning kernels: [`MorphTargets::morph`] writes caller-owned buffers and
//! allocates nothing.

use super::DeformError;
use crate::io::gltf::MorphTarget;
use glam::{Vec3, Vec4};

/// One target: the vertices it moves and their deltas.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SparseTarget {
    pub vertices: Vec<u32>,
    pub positions: Vec<Vec3>,
    /// Normal deltas, one per listed vertex, or empty (the target leaves normals).
    pub normals: Vec<Vec3>,
    /// Tangent deltas (x, y, z), one per listed vertex, or empty.
    pub tangents: Vec<Vec3>,
}

/// A mesh's morph targets, sparse.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MorphTargets {
    vertices: usize,
    targets: Vec<SparseTarget>,
}

impl MorphTargets {
    /// From dense targets (one delta a vertex, as glTF stores them) for a mesh of
    /// `vertices` vertices: each keeps the vertices whose position or normal delta is
    /// not zero.
    pub fn from_dense(vertices: usize, dense: &[MorphTarget]) -> Result<MorphTargets, DeformError> {
        let mut targets = Vec::with_capacity(dense.len());
        for t in dense {
            if t.positions.len() != vertices
                || !(t.normals.is_empty() || t.normals.len() == vertices)
                || !(t.tangents.is_empty() || t.tangents.len() == vertices)
            {
                return Err(DeformError::Length {
                    what: "morph target deltas",
                    expected: vertices,
                    found: t.positions.len(),
                });
            }
            let mut s = SparseTarget::default();
            for v in 0..vertices {
                let dn = t.normals.get(v).copied().unwrap_or(Vec3::ZERO);
                let dt = t.tangents.get(v).copied().unwrap_or(Vec3::ZERO);
                if t.positions[v] != Vec3::ZERO || dn != Vec3::ZERO || dt != Vec3::ZERO {
                    s.vertices.push(v as u32);
                    s.positions.push(t.positions[v]);
                    if !t.normals.is_empty() {
                        s.normals.push(dn);
                    }
                    if !t.tangents.is_empty() {
                        s.tangents.push(dt);
                    }
                }
            }
            targets.push(s);
        }
        Ok(MorphTargets { vertices, targets })
    }

    /// From sparse targets, checked: vertex indices below `vertices`, one delta each.
    pub fn new(vertices: usize, targets: Vec<SparseTarget>) -> Result<MorphTargets, DeformError> {
        for t in &targets {
            if t.positions.len() != t.vertices.len()
                || !(t.normals.is_empty() || t.normals.len() == t.vertices.len())
                || !(t.tangents.is_empty() || t.tangents.len() == t.vertices.len())
            {
                return Err(DeformError::Length {
                    what: "deltas of a sparse target",
                    expected: t.vertices.len(),
                    found: t.positions.len(),
                });
            }
            if let Some(&v) = t.vertices.iter().find(|&&v| v as usize >= vertices) {
                return Err(DeformError::Length {
                    what: "a target's vertex index (the mesh's vertices)",
                    expected: vertices,
                    found: v as usize,
                });
            }
        }
        Ok(MorphTargets { vertices, targets })
    }

    pub fn len(&self) -> usize {
        self.targets.len()
    }

    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    pub fn targets(&self) -> &[SparseTarget] {
        &self.targets
    }

    /// The morphed positions (and normals, when both normal slices are non-empty)
    /// into the outputs: the base copied, each target with a non-zero weight added
    /// over its vertices, the normals it touched renormalised.
    pub fn morph(
        &self,
        weights: &[f32],
        positions: &[Vec3],
        normals: &[Vec3],
        out_positions: &mut [Vec3],
        out_normals: &mut [Vec3],
    ) -> Result<(), DeformError> {
        let n = self.vertices;
        let check = |what: &'static str, found: usize, expected: usize| {
            if found == expected {
                Ok(())
            } else {
                Err(DeformError::Length {
                    what,
                    expected,
                    found,
                })
            }
        };
        check("morph weights", weights.len(), self.targets.len())?;
        check("positions", positions.len(), n)?;
        check("output positions", out_positions.len(), n)?;
        let with_normals = !normals.is_empty() && !out_normals.is_empty();
        if with_normals {
            check("normals", normals.len(), n)?;
            check("output normals", out_normals.len(), n)?;
        }
        out_positions.copy_from_slice(positions);
        if with_normals {
            out_normals.copy_from_slice(normals);
        }
        let active = || self.targets.iter().zip(weights).filter(|(_, &w)| w != 0.0);
        for (t, &w) in active() {
            // SAFETY: every index was checked below `vertices` when the targets were
            // made, and the outputs were checked to hold `vertices` entries.
            unsafe {
                for (&v, &d) in t.vertices.iter().zip(&t.positions) {
                    *out_positions.get_unchecked_mut(v as usize) += d * w;
                }
                if with_normals {
                    for (&v, &d) in t.vertices.iter().zip(&t.normals) {
                        *out_normals.get_unchecked_mut(v as usize) += d * w;
                    }
                }
            }
        }
        if with_normals {
            // Each touched normal renormalised: all of them at once when the active
            // targets touch more vertices than the mesh has (a face rig's do), else
            // target by target (renormalising twice changes nothing).
            let touched: usize = active()
                .filter(|(t, _)| !t.normals.is_empty())
                .map(|(t, _)| t.vertices.len())
                .sum();
            if touched >= n {
                for (m, &b) in out_normals.iter_mut().zip(normals) {
                    *m = m.normalize_or(b);
                }
            } else {
                for (t, _) in active().filter(|(t, _)| !t.normals.is_empty()) {
                    for &v in &t.vertices {
                        let m = &mut out_normals[v as usize];
                        *m = m.normalize_or(normals[v as usize]);
                    }
                }
            }
        }
        Ok(())
    }
}

impl MorphTargets {
    /// Tangents `(x, y, z, w)` morphed: `xyz = normalize(t0 + Σ w_t Δt_t)`, the
    /// handedness `w` kept. No allocation.
    pub fn morph_tangents(
        &self,
        weights: &[f32],
        tangents: &[Vec4],
        out: &mut [Vec4],
    ) -> Result<(), DeformError> {
        for (what, found, expected) in [
            ("morph weights", weights.len(), self.targets.len()),
            ("tangents", tangents.len(), self.vertices),
            ("output tangents", out.len(), self.vertices),
        ] {
            if found != expected {
                return Err(DeformError::Length {
                    what,
                    expected,
                    found,
                });
            }
        }
        out.copy_from_slice(tangents);
        let active = || {
            self.targets
                .iter()
                .zip(weights)
                .filter(|(t, &w)| w != 0.0 && !t.tangents.is_empty())
        };
        for (t, &w) in active() {
            for (&v, &d) in t.vertices.iter().zip(&t.tangents) {
                out[v as usize] += (d * w).extend(0.0);
            }
        }
        for (t, _) in active() {
            for &v in &t.vertices {
                let (m, b) = (out[v as usize], tangents[v as usize]);
                out[v as usize] = m.truncate().normalize_or(b.truncate()).extend(b.w);
            }
        }
        Ok(())
    }
}

/// `mesh` morphed by `weights`: positions and normals (computed first when the mesh
/// has none), and tangents when it has them.
pub fn morph_mesh(
    mesh: &crate::mesh::Mesh,
    targets: &MorphTargets,
    weights: &[f32],
) -> Result<crate::mesh::Mesh, DeformError> {
    let mut out = mesh.clone();
    if out.normals.len() != out.positions.len() {
        out.compute_normals();
    }
    let base = out.clone();
    targets.morph(
        weights,
        &base.positions,
        &base.normals,
        &mut out.positions,
        &mut out.normals,
    )?;
    if base.tangents.len() == base.positions.len() {
        targets.morph_tangents(weights, &base.tangents, &mut out.tangents)?;
    }
    Ok(out)
}

/// The morph weights of mesh `mesh` of `g` at time `t` of the animation named
/// `animation`: its weights track sampled, or, without one, the mesh's default weights
/// (zeros where the file gives none).
pub fn weights_at(
    g: &crate::io::gltf::Gltf,
    mesh: usize,
    animation: Option<&str>,
    t: f64,
) -> Vec<f32> {
    let m = &g.meshes[mesh];
    let n = m.morph_targets.len();
    let mut w = vec![0.0; n];
    for (o, d) in w.iter_mut().zip(&m.morph_weights) {
        *o = *d;
    }
    let track = animation.and_then(|a| {
        g.morph_animations
            .iter()
            .filter(|x| x.name == a)
            .flat_map(|x| &x.tracks)
            .find(|tr| tr.mesh == mesh && tr.targets == n)
    });
    if let Some(tr) = track {
        tr.sample(t, &mut w);
    }
    w
}
