//! A skeleton for a bare mesh: the mesh contracted to its curve skeleton (Au et al.
//! 2008) and, for a humanoid, a template of named joints fitted into that curve.
//!
//! The steps, one file each: [`remesh`] (a closed surface when the mesh cannot be
//! contracted as it is), [`contraction`], [`surgery`] (the contracted surface
//! collapsed to a graph, nodes moved back to the centres of their regions), [`curve`]
//! (the graph as a tree of joints), [`humanoid`] (the template).

pub mod contraction;
pub mod curve;
pub mod holes;
pub mod humanoid;
pub mod remesh;
pub mod section;
pub mod surgery;

pub use contraction::{contract, Contracted, ContractionError, ContractionOptions};
pub use curve::{curve_joints, skeleton_from_places, CurveTree, PlacedJoint};
pub use humanoid::{fit_humanoid, Humanoid, HumanoidError, RestPose};
pub use remesh::{solid_remesh, RemeshOptions};
pub use surgery::{surgery, CurveGraph};

use crate::mesh::Mesh;
use glam::DVec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurveOptions {
    /// Contract the mesh as it is only up to this many (welded) vertices; larger
    /// meshes are remeshed to [`CurveOptions::remesh`]'s grid first (the contraction's
    /// sparse solves grow faster than the vertex count).
    pub max_vertices: usize,
    /// A closed surface with fewer vertices is subdivided (midpoints, up to four
    /// times) to at least this many first: a few hundred vertices contract to a
    /// handful of nodes.
    pub min_vertices: usize,
    pub remesh: RemeshOptions,
    pub contraction: ContractionOptions,
    /// Leaf branches shorter than this fraction of the size (the box's diagonal) are
    /// pruned.
    pub twig: f64,
    /// Leaf branches shorter than this many times the shape's radius where they
    /// branch off are pruned too.
    pub bump: f64,
    /// Leaf branches that turn back toward the shape's centre, shorter than this
    /// fraction of the size, are pruned too (spurs along a limb).
    pub fold: f64,
    /// Rounds of smoothing of the curve's branches.
    pub smoothing: usize,
    /// Joints along a branch where the curve leaves its chord by this fraction of the
    /// size.
    pub bend: f64,
}

impl Default for CurveOptions {
    fn default() -> Self {
        CurveOptions {
            max_vertices: 40_000,
            min_vertices: 4000,
            remesh: RemeshOptions::default(),
            contraction: ContractionOptions::default(),
            twig: 0.04,
            bump: 2.0,
            fold: 0.15,
            smoothing: 5,
            bend: 0.01,
        }
    }
}

/// Why the mesh was remeshed before contraction (`None`: contracted as it is).
#[derive(Clone, Debug, PartialEq)]
pub enum Remeshed {
    /// Its welded surface has open borders or non-manifold edges.
    NotClosed {
        border_edges: usize,
        non_manifold_edges: usize,
    },
    /// More vertices than [`CurveOptions::max_vertices`].
    TooLarge { vertices: usize },
}

impl std::fmt::Display for Remeshed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Remeshed::NotClosed {
                border_edges,
                non_manifold_edges,
            } => write!(
                f,
                "the surface is not closed ({border_edges} border edges, {non_manifold_edges} non-manifold)"
            ),
            Remeshed::TooLarge { vertices } => write!(
                f,
                "{vertices} vertices are more than the contraction takes as they are"
            ),
        }
    }
}

/// What the curve skeleton's extraction did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CurveReport {
    pub input_vertices: usize,
    pub welded_vertices: usize,
    pub remeshed: Option<Remeshed>,
    /// Border loops closed by fans before contraction.
    pub holes_closed: usize,
    /// Vertices of the surface that was contracted.
    pub contracted_vertices: usize,
    pub rounds: usize,
    pub area_ratio: f64,
    pub nodes: usize,
    pub cycles_broken: usize,
    pub pruned: usize,
    pub pieces: usize,
    pub seconds: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurveError {
    #[error("the mesh has no triangle to contract")]
    Empty,
    #[error(transparent)]
    Contraction(#[from] ContractionError),
}

/// The surface to contract, what was done to it (why it was remeshed, the welded
/// vertex count, the holes closed).
pub type Surface = (Vec<DVec3>, Vec<[u32; 3]>, Option<Remeshed>, usize, usize);

/// The surface to contract: the mesh welded, its holes closed, or remeshed when it
/// cannot be contracted as it is (and why).
pub fn contraction_surface(mesh: &Mesh, options: &CurveOptions) -> Result<Surface, CurveError> {
    if mesh.num_triangles() == 0 || mesh.num_vertices() == 0 {
        return Err(CurveError::Empty);
    }
    // Welded only when it closes the surface: marching-cubes-like meshes have
    // distinct vertices at one place that welding would make non-manifold.
    let (rep, count) = if mesh.edges().is_closed_manifold() {
        (
            (0..mesh.num_vertices() as u32).collect(),
            mesh.num_vertices(),
        )
    } else {
        mesh.weld(1e-6)
    };
    let mut pos = vec![DVec3::ZERO; count];
    for (p, &r) in mesh.positions.iter().zip(&rep) {
        pos[r as usize] = p.as_dvec3();
    }
    let tris: Vec<[u32; 3]> = mesh
        .triangles()
        .map(|t| t.map(|i| rep[i as usize]))
        .collect();
    let welded = Mesh {
        positions: pos.iter().map(|p| p.as_vec3()).collect(),
        indices: tris.iter().flatten().copied().collect(),
        ..Mesh::default()
    };
    let mut report = welded.edges();
    let (mut pos, mut tris) = (pos, tris);
    let mut holes = 0;
    if report.boundary > 0 && report.non_manifold == 0 && report.inconsistent == 0 {
        // Open borders are closed by fans first: voxels would lose thin parts.
        if let Some(k) = holes::close_holes(&mut pos, &mut tris) {
            holes = k;
            let closed = Mesh {
                positions: pos.iter().map(|p| p.as_vec3()).collect(),
                indices: tris.iter().flatten().copied().collect(),
                ..Mesh::default()
            };
            report = closed.edges();
        }
    }
    let why = if !report.is_closed_manifold() {
        Some(Remeshed::NotClosed {
            border_edges: report.boundary,
            non_manifold_edges: report.non_manifold,
        })
    } else if count > options.max_vertices {
        Some(Remeshed::TooLarge { vertices: count })
    } else {
        None
    };
    if why.is_none() {
        // Degenerate triangles stay: the Laplacian leaves them out. A coarse surface
        // is subdivided (its shape unchanged) so that the curve gets nodes enough.
        let mut rounds = 0;
        while pos.len() < options.min_vertices && rounds < 4 {
            tris = crate::rig::laplacian::subdivide(&mut pos, &tris);
            rounds += 1;
        }
        return Ok((pos, tris, None, count, holes));
    }
    // Closing seals holes, but also joins parts that nearly touch (legs side by
    // side): only an open surface gets it.
    let remesh = match why {
        Some(Remeshed::NotClosed { .. }) => options.remesh,
        _ => RemeshOptions {
            closing: 0,
            ..options.remesh
        },
    };
    let re = solid_remesh(&welded, &remesh).ok_or(CurveError::Empty)?;
    let pos = re.positions.iter().map(|p| p.as_dvec3()).collect();
    Ok((pos, re.triangles().collect(), why, count, holes))
}

/// The curve skeleton of `mesh`: the graph (nodes refined onto the original surface's
/// centres) and its tree, pruned.
pub fn curve_skeleton(
    mesh: &Mesh,
    options: &CurveOptions,
) -> Result<(CurveGraph, CurveTree, CurveReport), CurveError> {
    let clock = std::time::Instant::now();
    let (pos, tris, remeshed, welded, holes) = contraction_surface(mesh, options)?;
    let contracted = contract(&pos, &tris, &options.contraction)?;
    let graph = surgery(&pos, &contracted.positions, &tris);
    let mut tree = CurveTree::new(&graph);
    let size = mesh.diagonal() as f64;
    tree.prune(options.twig * size, options.bump, options.fold * size);
    tree.smooth(options.smoothing);
    let report = CurveReport {
        input_vertices: mesh.num_vertices(),
        welded_vertices: welded,
        remeshed,
        holes_closed: holes,
        contracted_vertices: pos.len(),
        rounds: contracted.rounds,
        area_ratio: contracted.area_ratio,
        nodes: graph.nodes.len(),
        cycles_broken: tree.cycles_broken,
        pruned: tree.pruned(),
        pieces: tree.pieces().len(),
        seconds: clock.elapsed().as_secs_f64(),
    };
    Ok((graph, tree, report))
}

/// What [`skeleton_of`] found: the template when the shape is a humanoid, else the
/// curve's own joints and why it is not.
#[derive(Clone, Debug)]
pub struct Found {
    pub skeleton: crate::Skeleton,
    pub joints: Vec<PlacedJoint>,
    pub humanoid: Result<Humanoid, HumanoidError>,
    pub tree: CurveTree,
    pub report: CurveReport,
}

/// Which kind of skeleton [`skeleton_of`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Want {
    /// The humanoid template when it fits, else the curve skeleton.
    Auto,
    /// The curve skeleton, whatever the shape.
    Curve,
}

/// The skeleton of a bare mesh, in its rest pose (offsets, zero rotations) and its
/// coordinates: curve skeleton, then the humanoid template fitted into it when
/// `want` allows and it fits; `up` and `front` as [`fit_humanoid`] takes them.
pub fn skeleton_of(
    mesh: &Mesh,
    options: &CurveOptions,
    want: Want,
    up: glam::Vec3,
    front: glam::Vec3,
) -> Result<Found, CurveError> {
    let (_, tree, report) = curve_skeleton(mesh, options)?;
    let humanoid = match want {
        Want::Auto => fit_humanoid(&tree, mesh, up, front),
        Want::Curve => Err(HumanoidError::NotHumanoid(
            "the curve skeleton was asked for".into(),
        )),
    };
    let joints = match &humanoid {
        Ok(h) => h.joints.clone(),
        Err(_) => curve_joints(&tree, options.bend * mesh.diagonal() as f64),
    };
    Ok(Found {
        skeleton: skeleton_from_places(&joints),
        joints,
        humanoid,
        tree,
        report,
    })
}

/// A clip of one frame: the skeleton at rest (for writing a skeleton as BVH).
pub fn rest_clip(skeleton: &crate::Skeleton) -> crate::Clip {
    let pose = crate::Pose::rest(skeleton);
    crate::Clip::new(
        skeleton.clone(),
        1.0 / 30.0,
        pose.rotations,
        pose.translations,
    )
    .expect("one frame of every joint")
}
