//! Mesh sequences (every frame's points stored, as a cloth or a fluid simulation
//! leaves them), in the three forms tools exchange them:
//! - PC2 point caches (Blender, 3ds Max): points only, no triangles, no frame rate;
//! - a folder of OBJ files, one a frame, in the order of the numbers in their names
//!   (`frame_2.obj` before `frame_10.obj`), every file the first one's mesh;
//! - glTF: written as morph-target animation (frame 0 the mesh, frame k its target
//!   k − 1, one weight per target, keys at k / fps where only target k − 1 weighs 1, so
//!   that LINEAR interpolation between keys blends neighbouring frames as a sequence
//!   player does); read back from any glTF animation, every mesh placed as
//!   [`super::scene::Scene::mesh_at`] places it (a skinned character reads as its bake).

use super::scene::Scene;
use super::DeformError;
use crate::io::gltf::{
    read_gltf, write_gltf_document, Gltf, Interpolation, Materials, MeshAsset, MorphAnimation,
    MorphTarget, WeightsTrack,
};
use crate::io::pc2::{read_obj_sequence, read_pc2, write_pc2, PointCache};
use crate::mesh::Mesh;
use crate::skin::Method;
use glam::{Mat4, Vec3};
use std::path::{Path, PathBuf};

/// A mesh sequence as read.
#[derive(Debug, Clone)]
pub struct MeshSequence {
    /// The first frame's mesh (triangles, texture coordinates): `None` from a PC2
    /// file, which holds points only.
    pub mesh: Option<Mesh>,
    pub frames: PointCache,
    /// Frames a second, where the file says (glTF); `None` for PC2 and OBJ.
    pub fps: Option<f64>,
}

#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    #[error("{0}")]
    Io(#[from] crate::io::Error),
    #[error("{0}")]
    Deform(#[from] DeformError),
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
}

fn invalid(path: &Path, message: impl Into<String>) -> SequenceError {
    SequenceError::Invalid {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// How a path holds a sequence, by its extension (a folder has none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SequenceFormat {
    Pc2,
    ObjFolder,
    Gltf,
}

impl SequenceFormat {
    pub fn of(path: &Path) -> Option<SequenceFormat> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("pc2") => Some(SequenceFormat::Pc2),
            Some("glb" | "gltf") => Some(SequenceFormat::Gltf),
            None => Some(SequenceFormat::ObjFolder),
            _ => None,
        }
    }
}

const FORMATS: &str =
    "a PC2 point cache (.pc2), a folder of OBJ files, or a glTF animation (.glb, .gltf)";

/// Reads a sequence from a `.pc2` file, a folder of `.obj` files, or a glTF file's
/// animation `animation` (by name or index; the first by default) sampled at `fps`
/// (by default the animation's own rate).
pub fn read_sequence(
    path: &Path,
    animation: Option<&str>,
    fps: Option<f64>,
) -> Result<MeshSequence, SequenceError> {
    match SequenceFormat::of(path) {
        Some(SequenceFormat::Pc2) => Ok(MeshSequence {
            mesh: None,
            frames: read_pc2(path)?,
            fps: None,
        }),
        Some(SequenceFormat::ObjFolder) if path.is_dir() => {
            let files = numbered_obj_files(path)?;
            let (mesh, frames) = read_obj_sequence(&files)?;
            Ok(MeshSequence {
                mesh: Some(mesh),
                frames,
                fps: None,
            })
        }
        Some(SequenceFormat::Gltf) => {
            let g = read_gltf(path)?;
            if g.meshes.is_empty() {
                return Err(invalid(path, "no mesh in this glTF file"));
            }
            let scene = Scene::new(&g)?;
            let name = scene
                .pick(animation)
                .map_err(|e| invalid(path, e))?
                .ok_or_else(|| invalid(path, "no animation: a glTF sequence is an animation"))?;
            let fps = fps.unwrap_or_else(|| scene.fps(name));
            let (mesh, frames) = scene.bake(name, fps, Method::Lbs)?;
            Ok(MeshSequence {
                mesh: Some(mesh),
                frames,
                fps: Some(fps),
            })
        }
        _ => Err(invalid(path, format!("expected {FORMATS}"))),
    }
}

impl MeshSequence {
    /// The mesh whose vertices the sequence's points move: `rest` when given (an OBJ, or
    /// a glTF file's meshes as [`super::scene::scene_mesh`] places them at rest), else
    /// the sequence's own first frame, else, for a PC2 file `x.pc2`, `x.obj` (or
    /// `x.glb`, `x.gltf`) beside it, as Blender exports the two. `None` when there is
    /// none; an error when its vertex count is not the sequence's point count.
    pub fn rest_mesh(
        &self,
        path: &Path,
        rest: Option<&Path>,
    ) -> Result<Option<Mesh>, SequenceError> {
        let read = |p: &Path| -> Result<Mesh, SequenceError> {
            match SequenceFormat::of(p) {
                Some(SequenceFormat::Gltf) => Ok(super::scene::scene_mesh(
                    &read_gltf(p)?,
                    None,
                    0.0,
                    Method::Lbs,
                )?),
                _ if has_obj_extension(p) => Ok(crate::io::obj::read_obj(p)?),
                _ => Err(invalid(p, "a rest mesh is an OBJ or glTF file")),
            }
        };
        let beside = || {
            ["obj", "glb", "gltf"]
                .iter()
                .map(|e| path.with_extension(e))
                .find(|p| p.is_file())
        };
        let (mesh, from) = match (rest, &self.mesh) {
            (Some(r), _) => (read(r)?, r.to_path_buf()),
            (None, Some(m)) => return Ok(Some(m.clone())),
            (None, None) => match beside() {
                Some(p) => (read(&p)?, p),
                None => return Ok(None),
            },
        };
        if mesh.num_vertices() != self.frames.points {
            return Err(invalid(
                path,
                format!(
                    "{} points a frame, where the rest mesh {} has {} vertices",
                    self.frames.points,
                    from.display(),
                    mesh.num_vertices()
                ),
            ));
        }
        Ok(Some(mesh))
    }
}

fn has_obj_extension(p: &Path) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
}

/// The `.obj` files of folder `dir` in the order of the numbers in their names.
pub fn numbered_obj_files(dir: &Path) -> Result<Vec<PathBuf>, SequenceError> {
    let rd = std::fs::read_dir(dir).map_err(|e| crate::io::Error::io(dir, e))?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && has_obj_extension(p))
        .collect();
    if files.is_empty() {
        return Err(invalid(dir, "no .obj files in this folder"));
    }
    files.sort_by_cached_key(|p| natural_key(&p.file_name().unwrap_or_default().to_string_lossy()));
    Ok(files)
}

/// A name cut into text and numbers, numbers compared by value (`frame_2` < `frame_10`).
fn natural_key(name: &str) -> Vec<(String, u128)> {
    let mut key = Vec::new();
    let mut text = String::new();
    let mut chars = name.chars().peekable();
    while let Some(c) = chars.next() {
        if c.is_ascii_digit() {
            let mut n = c.to_digit(10).unwrap() as u128;
            while let Some(d) = chars.peek().and_then(|d| d.to_digit(10)) {
                n = n.saturating_mul(10).saturating_add(d as u128);
                chars.next();
            }
            key.push((std::mem::take(&mut text), n));
        } else {
            text.push(c);
        }
    }
    key.push((text, 0));
    key
}

impl Scene<'_> {
    /// Animation `name` sampled at `fps` from time 0 to its end (sample k at k / fps):
    /// the first sample's mesh, and every sample's points.
    pub fn bake(
        &self,
        name: &str,
        fps: f64,
        method: Method,
    ) -> Result<(Mesh, PointCache), DeformError> {
        let duration = self.duration(name);
        let samples = sample_count(duration, fps);
        let mut first = None;
        let mut frames = PointCache {
            start: 0.0,
            rate: 1.0,
            points: 0,
            positions: Vec::new(),
        };
        for k in 0..samples {
            let m = self.mesh_at(Some(name), (k as f64 / fps).min(duration), method)?;
            frames.points = m.num_vertices();
            frames.positions.extend(&m.positions);
            first.get_or_insert(m);
        }
        Ok((first.expect("at least one sample"), frames))
    }
}

/// Samples at `fps` from 0 to `duration`, both ends included when they fall on one.
pub fn sample_count(duration: f64, fps: f64) -> usize {
    (duration * fps + 1e-6).floor() as usize + 1
}

/// Writes `count` frames, frame k made by `frame(k)` (each the first one's mesh), to
/// `path`: a `.pc2` file (start frame 0, sample rate 1), a `.glb`/`.gltf` morph
/// animation at `fps`, or a folder of `frame_0000.obj`, ... (created). Every frame is
/// made before anything is written: a failure leaves no half-written sequence.
pub fn write_sequence(
    path: &Path,
    fps: f64,
    count: usize,
    mut frame: impl FnMut(usize) -> Result<Mesh, DeformError>,
) -> Result<(), SequenceError> {
    let format = SequenceFormat::of(path)
        .ok_or_else(|| invalid(path, format!("a sequence is written as {FORMATS}")))?;
    if count == 0 {
        return Err(invalid(path, "no frames to write"));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(invalid(
            path,
            format!("{fps} frames a second: expected a positive rate"),
        ));
    }
    let mut meshes: Vec<Mesh> = Vec::with_capacity(if format == SequenceFormat::ObjFolder {
        count
    } else {
        1
    });
    let mut frames = PointCache {
        start: 0.0,
        rate: 1.0,
        points: 0,
        positions: Vec::new(),
    };
    let mut normals = Vec::new();
    for k in 0..count {
        let mut m = frame(k)?;
        if let Some(first) = meshes.first() {
            if m.num_vertices() != first.num_vertices() || m.indices != first.indices {
                return Err(invalid(
                    path,
                    format!(
                        "frame {k} is not the first frame's mesh (a sequence moves points only)"
                    ),
                ));
            }
        }
        frames.points = m.num_vertices();
        frames.positions.extend(&m.positions);
        if format == SequenceFormat::Gltf {
            if m.normals.len() != m.positions.len() {
                m.compute_normals();
            }
            normals.extend(&m.normals);
        }
        if format == SequenceFormat::ObjFolder || meshes.is_empty() {
            meshes.push(m);
        }
    }
    match format {
        SequenceFormat::Pc2 => write_pc2(path, &frames)?,
        SequenceFormat::ObjFolder => {
            std::fs::create_dir_all(path).map_err(|e| crate::io::Error::io(path, e))?;
            for (k, m) in meshes.iter().enumerate() {
                crate::io::obj::write_obj(path.join(format!("frame_{k:04}.obj")), m)?;
            }
        }
        SequenceFormat::Gltf => write_gltf_document(
            path,
            &morph_sequence(meshes.swap_remove(0), &frames, &normals, fps),
        )?,
    }
    Ok(())
}

/// A sequence read (with its mesh) as a glTF document of morph-target animation at
/// `fps`, each frame's normals computed from its points: what a viewer plays. The
/// mesh gives triangles and texture coordinates, frame 0 its positions (a PC2's rest
/// mesh may be in another pose). `None` for points without a mesh (PC2).
pub fn sequence_gltf(seq: &MeshSequence, fps: f64) -> Option<Gltf> {
    let mut first = seq.mesh.clone()?;
    let n = seq.frames.points;
    let mut normals = Vec::with_capacity(seq.frames.positions.len());
    let mut m = first.clone();
    for k in 0..seq.frames.samples() {
        m.positions
            .copy_from_slice(&seq.frames.positions[k * n..(k + 1) * n]);
        m.compute_normals();
        normals.extend(&m.normals);
    }
    first.positions.copy_from_slice(seq.frames.sample(0));
    first.normals = normals[..n].to_vec();
    Some(morph_sequence(first, &seq.frames, &normals, fps))
}

/// A sequence as a glTF document: `first` the mesh, frame k > 0 its target k − 1
/// (position and normal deltas), one LINEAR weights track with a key a frame.
fn morph_sequence(first: Mesh, frames: &PointCache, normals: &[Vec3], fps: f64) -> Gltf {
    let n = frames.points;
    let count = frames.samples();
    let targets: Vec<MorphTarget> = (1..count)
        .map(|k| MorphTarget {
            positions: frames
                .sample(k)
                .iter()
                .zip(frames.sample(0))
                .map(|(a, b)| *a - *b)
                .collect(),
            normals: normals[k * n..(k + 1) * n]
                .iter()
                .zip(&normals[..n])
                .map(|(a, b)| *a - *b)
                .collect(),
            tangents: Vec::new(),
        })
        .collect();
    let t = targets.len();
    let mut values = vec![0.0f32; count * t];
    for k in 1..count {
        values[k * t + (k - 1)] = 1.0;
    }
    let mut mesh = first;
    mesh.normals = normals[..n].to_vec();
    mesh.tangents.clear();
    Gltf {
        skins: Vec::new(),
        meshes: vec![MeshAsset {
            name: "sequence".into(),
            mesh,
            skin: None,
            weights: None,
            morph_weights: vec![0.0; t],
            morph_targets: targets,
            extras: None,
            transform: Mat4::IDENTITY,
            primitives: Vec::new(),
            parent_joint: None,
        }],
        materials: Materials::default(),
        morph_animations: if t == 0 {
            Vec::new()
        } else {
            vec![MorphAnimation {
                name: "sequence".into(),
                tracks: vec![WeightsTrack {
                    mesh: 0,
                    interpolation: Interpolation::Linear,
                    times: (0..count).map(|k| k as f64 / fps).collect(),
                    values,
                    targets: t,
                }],
            }]
        },
        warnings: Vec::new(),
    }
}
