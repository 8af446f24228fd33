//! A scene: one character as the viewer shows it (skeleton, mesh, weights, clips),
//! loaded from a file or an upload, with every frame's joint positions and skinning
//! palette computed by the core. The page only picks a frame and draws.
//!
//! A bare skeleton (BVH, or a glTF skin without a mesh) gets a generated body rigged by
//! bone heat; an OBJ gets the skeleton given with `--skeleton`, or none (a still mesh);
//! a glTF character keeps its own weights.

use osteon::glam::{Mat4, Vec3};
use osteon::io::bvh::{parse_bvh, ReadOptions};
use osteon::io::gltf::{parse_gltf, Gltf};
use osteon::io::obj::parse_obj;
use osteon::math::euler::quat_to_euler_near;
use osteon::rig::{BodyOptions, HeatOptions};
use osteon::skin::{palette, rest_inverse_bind, DqsPalette, Method, Rig, SkinWeights};
use osteon::{forward_kinematics, Axis, Clip, JointDef, Mesh, Pose, Skeleton};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How weights are made for a mesh that comes without them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WeightMethod {
    #[default]
    Heat,
    Distance,
}

/// How files are turned into scenes.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// The skeleton (BVH or glTF) an OBJ mesh is rigged to.
    pub skeleton: Option<PathBuf>,
    /// The mesh (OBJ or glTF) a PC2 point cache moves; by default `x.obj` beside
    /// `x.pc2`.
    pub rest: Option<PathBuf>,
    /// Frames a second of a mesh sequence (PC2 and OBJ files say none); 30 by default.
    pub sequence_fps: Option<f64>,
    pub weights: WeightMethod,
    pub bvh: ReadOptions,
}

/// Texels a joint takes in the palette texture: 3 for the LBS matrix rows, 2 for the
/// dual quaternion, and 3 more for the scale part of DQS when a clip is not rigid.
pub const RIGID_TEXELS: usize = 5;
pub const SCALED_TEXELS: usize = 8;

/// A clip as served: resampled to at least 60 fps so that playback never steps, and
/// every frame's data computed once.
#[derive(Clone)]
pub struct ServedClip {
    pub name: String,
    pub clip: Clip,
    /// Frame-major: `3 * joints` floats a frame, world joint positions.
    pub positions: Vec<f32>,
    /// Frame-major: `4 * texels * joints` floats a frame (see [`RIGID_TEXELS`]).
    pub palette: Vec<f32>,
    pub texels: usize,
    /// Frame-major: the mesh's morph weights a frame (one per target), sampled from
    /// the animation of the clip's name; empty when it has none (the defaults hold).
    pub weights: Vec<f32>,
    /// Frame-major: each wrinkle's amplitude a frame (see [`Wrinkling`]); empty
    /// without wrinkles.
    pub amplitudes: Vec<f32>,
    /// Frame-major: the skinned lattice's control points (3C a frame); empty without.
    pub control: Vec<f32>,
}

/// Dynamic wrinkles across the elbows and knees (by name) that bend in a clip: the
/// core computes each frame's amplitudes from the skinned curves alone, the page
/// raises each vertex along its skinned normal by its strongest wrinkle's amplitude
/// times its weight.
pub struct Wrinkling {
    pub wrinkles: osteon::deform::Wrinkles,
    /// Each vertex's strongest wrinkle and weight.
    pub strongest: Vec<(u32, f32)>,
    /// The vertices the amplitudes need, and their weights alone.
    needed: Vec<u32>,
    needed_weights: SkinWeights,
}

/// A mesh's blend shapes as the page morphs them: dense targets, their names and
/// default weights, and the weights tracks of the file's animations.
pub struct Morph {
    pub names: Vec<String>,
    pub defaults: Vec<f32>,
    pub targets: Vec<osteon::io::gltf::MorphTarget>,
    pub sparse: osteon::deform::MorphTargets,
    pub tracks: Vec<(String, osteon::io::gltf::WeightsTrack)>,
}

impl Morph {
    /// Mesh `index` of `g`'s targets, when it has some.
    fn of(g: &Gltf, index: usize) -> Result<Option<Arc<Morph>>, String> {
        let m = &g.meshes[index];
        if m.morph_targets.is_empty() {
            return Ok(None);
        }
        let t = m.morph_targets.len();
        let names = m
            .extras
            .as_ref()
            .and_then(|e| e.get("targetNames"))
            .and_then(|n| n.as_array())
            .map(|a| {
                a.iter()
                    .map(|x| x.as_str().unwrap_or("").to_string())
                    .collect::<Vec<_>>()
            })
            .filter(|n| n.len() == t)
            .unwrap_or_else(|| (0..t).map(|k| format!("target {k}")).collect());
        let mut defaults = vec![0.0; t];
        for (d, w) in defaults.iter_mut().zip(&m.morph_weights) {
            *d = *w;
        }
        let tracks = g
            .morph_animations
            .iter()
            .flat_map(|a| {
                a.tracks
                    .iter()
                    .filter(|tr| tr.mesh == index && tr.targets == t)
                    .map(|tr| (a.name.clone(), tr.clone()))
            })
            .collect();
        Ok(Some(Arc::new(Morph {
            names,
            defaults,
            sparse: osteon::deform::MorphTargets::from_dense(
                m.mesh.num_vertices(),
                &m.morph_targets,
            )
            .map_err(|e| e.to_string())?,
            targets: m.morph_targets.clone(),
            tracks,
        })))
    }

    /// The weights at time `t` of the animation `name` (the defaults without one).
    pub fn weights_at(&self, name: &str, t: f64) -> Vec<f32> {
        let mut w = self.defaults.clone();
        if let Some((_, tr)) = self.tracks.iter().find(|(n, _)| n == name) {
            tr.sample(t, &mut w);
        }
        w
    }
}

/// A character ready to serve.
pub struct Scene {
    pub name: String,
    pub skeleton: Skeleton,
    pub mesh: Option<Mesh>,
    pub weights: Option<SkinWeights>,
    pub inverse_bind: Vec<Mat4>,
    /// The transform above the skeleton (glTF parent nodes).
    pub root: Mat4,
    /// Shared, so that a scene whose weights are refined keeps its clips.
    pub clips: Arc<Vec<ServedClip>>,
    /// Warnings from reading and what rigging did.
    pub notes: Vec<String>,
    /// Weights by distance for now, by bone heat to come (see [`Scene::refined`]).
    pub refining: bool,
    /// The base colour of the mesh's material: its texture (drawn with the mesh's
    /// texture coordinates) and factor. `None`: the viewer's own clay.
    pub look: Option<Arc<BaseColor>>,
    /// A character steered by motion matching (`osteon view --steer`), shared by the
    /// scene's versions.
    pub steer: Option<Arc<Steering>>,
    /// The mesh's blend shapes, morphed before skinning.
    pub morph: Option<Arc<Morph>>,
    /// Wrinkles inside the bends, when the skeleton has elbows or knees that bend.
    pub wrinkling: Option<Arc<Wrinkling>>,
    /// A lattice around the bind mesh, its control points skinned (free-form
    /// deformation driven by the skeleton): the page deforms the mesh through it on
    /// demand.
    pub lattice: Option<Arc<osteon::deform::SkinnedLattice>>,
    /// What the methods that need it compute once from the bind mesh, each on its
    /// first request (a scene whose page never shows CoR never pays for its centres):
    /// CoR's centres, delta mush's rest offsets, direct delta mush's moments.
    pub prepared: Arc<[std::sync::OnceLock<Option<osteon::skin::Prepared>>; 3]>,
    /// Bounding volumes per bone for picking, fitted on the first request (over the
    /// bind pose and frames of every clip).
    pub volumes: Arc<std::sync::OnceLock<Option<osteon::volumes::BoneVolumes>>>,
    /// Skin on springs, stepped frame after frame as the page asks (a frame before
    /// the last starts the clip again from rest).
    pub springs: Arc<std::sync::Mutex<Option<Springs>>>,
}

/// The springs of one clip at one frame.
pub struct Springs {
    clip: usize,
    frame: usize,
    jiggle: osteon::deform::Jiggle,
    skinned: Vec<Vec3>,
    shown: Vec<Vec3>,
    /// The springs' state at every `spacing`-th frame stepped (frame, state, shown),
    /// so that going back in the clip starts from the nearest before, not from rest
    /// at frame 0 (a 4,500-frame clip re-stepped took seconds).
    checkpoints: Vec<(usize, osteon::deform::Jiggle, Vec<Vec3>)>,
    spacing: usize,
}

/// Spring checkpoints kept for a clip at most (each holds four vectors a vertex).
const CHECKPOINTS: usize = 32;

/// A motion-matching database and the character playing it.
pub struct Steering {
    pub db: osteon::motion::MatchingDatabase,
    pub controller: std::sync::Mutex<osteon::motion::Controller>,
    /// Walking and running speeds of the captures (the clips' units a second): what
    /// a stick pushed all the way asks for.
    pub walk: f32,
    pub run: f32,
}

/// A glTF material's base colour, as the page draws it.
#[derive(Debug, Clone, PartialEq)]
pub struct BaseColor {
    pub factor: [f32; 4],
    /// The image's bytes and media type, when the material has a texture and the mesh
    /// texture coordinates.
    pub texture: Option<(String, Vec<u8>)>,
}

/// The base colour of `mesh`'s first primitive's material.
fn base_color(g: &Gltf, mesh: &osteon::io::gltf::MeshAsset) -> Option<Arc<BaseColor>> {
    let m = mesh.primitives.iter().find_map(|p| p.material)?;
    let texture = g
        .materials
        .base_color_image(m)
        .filter(|im| !im.bytes.is_empty() && mesh.mesh.uvs.len() == mesh.mesh.num_vertices())
        .map(|im| (im.mime.clone(), im.bytes.clone()));
    Some(Arc::new(BaseColor {
        factor: g.materials.base_color_factor(m),
        texture,
    }))
}

/// The most palette data a scene serves; longer clips are resampled to fit.
const FRAME_BYTES_BUDGET: usize = 256 << 20;

/// Reads `path` (BVH, glTF/GLB or OBJ, or a mesh sequence: a folder of numbered OBJ
/// files or a PC2 point cache with its rest mesh, played at 30 fps unless
/// [`LoadOptions::sequence_fps`] says) into a scene.
pub fn load_path(path: &Path, options: &LoadOptions) -> Result<Scene, String> {
    if path.is_dir() || extension(path) == "pc2" {
        use osteon::deform::sequence::{read_sequence, sequence_gltf};
        let mut seq = read_sequence(path, None, None).map_err(|e| e.to_string())?;
        seq.mesh = seq
            .rest_mesh(path, options.rest.as_deref())
            .map_err(|e| e.to_string())?;
        let g = sequence_gltf(&seq, options.sequence_fps.unwrap_or(30.0)).ok_or_else(|| {
            format!(
                "{}: a PC2 file holds points only: give the mesh with --rest MESH.obj, or put {} beside it",
                path.display(),
                path.with_extension("obj").file_name().unwrap_or_default().to_string_lossy()
            )
        })?;
        let name = path
            .file_name()
            .map_or("sequence".into(), |n| n.to_string_lossy().into_owned());
        return gltf_character(name, g);
    }
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    load(path, &bytes, path.parent(), options)
}

/// Reads an upload (BVH, GLB, self-contained glTF, or OBJ) named `name` into a scene.
pub fn load_bytes(name: &str, bytes: &[u8], options: &LoadOptions) -> Result<Scene, String> {
    // An upload has no folder: a glTF's external buffers cannot be found.
    let options = LoadOptions {
        skeleton: None,
        ..options.clone()
    };
    load(Path::new(name), bytes, None, &options)
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default()
}

fn load(
    path: &Path,
    bytes: &[u8],
    dir: Option<&Path>,
    options: &LoadOptions,
) -> Result<Scene, String> {
    let name = path
        .file_name()
        .map_or("scene".into(), |n| n.to_string_lossy().into_owned());
    let ext = extension(path);
    let in_file = |e: osteon::io::ParseError| e.in_file(path).to_string();
    let character = match ext.as_str() {
        "bvh" => {
            let bvh = parse_bvh(bytes, &options.bvh).map_err(in_file)?;
            let notes = bvh.warnings.iter().map(|w| w.to_string()).collect();
            let skeleton = bvh.clip.skeleton().clone();
            body_character(name, skeleton, vec![("motion".into(), bvh.clip)], notes)?
        }
        "glb" | "gltf" => {
            let g = parse_gltf(bytes, dir).map_err(|e| format!("{}: {e}", path.display()))?;
            gltf_character(name, g)?
        }
        "obj" => {
            let mesh = parse_obj(bytes).map_err(in_file)?;
            obj_character(name, mesh, options)?
        }
        "json" => graph_walk(name, path, bytes, options)?,
        "pc2" => {
            return Err(format!(
                "{}: a PC2 file holds points only: open it with `osteon view {} --rest MESH.obj`",
                path.display(),
                name
            ))
        }
        _ => {
            return Err(format!(
                "{}: not a file the viewer reads (.bvh, .glb, .gltf, .obj, a motion graph .json)",
                path.display()
            ))
        }
    };
    Ok(character)
}

/// A character steered by motion matching over the clips of `paths` (BVH files of
/// one rig, each also mirrored left to right), in a body generated around its
/// skeleton: `osteon view --steer`.
pub fn steer_scene(paths: &[PathBuf], options: &LoadOptions) -> Result<Scene, String> {
    let clips = paths
        .iter()
        .map(|p| {
            let bytes = std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()))?;
            parse_bvh(&bytes, &options.bvh)
                .map(|b| b.clip)
                .map_err(|e| e.in_file(p).to_string())
        })
        .collect::<Result<Vec<_>, _>>()?;
    let o = osteon::motion::MatchingOptions {
        mirror: true,
        ..Default::default()
    };
    let db = osteon::motion::MatchingDatabase::new(&clips, &o).map_err(|e| e.to_string())?;
    let (walk, run) = db.walk_and_run_speeds();
    let controller = osteon::motion::Controller::new(&db, Default::default());
    let skeleton = db.clips[0].skeleton().clone();
    let c0 = &db.clips[0];
    let first = Clip::new(
        c0.skeleton().clone(),
        c0.frame_time(),
        c0.frame(0).rotations.to_vec(),
        c0.frame(0).translations.to_vec(),
    )
    .map_err(|e| e.to_string())?;
    let note = format!(
        "steered by motion matching: {} frames of {} clips (and their mirror images); WASD to walk, Shift to run (walk {walk:.2}, run {run:.2} units a second)",
        db.len(),
        paths.len(),
    );
    let name = paths
        .first()
        .and_then(|p| p.file_stem())
        .map(|s| format!("{} (steered)", s.to_string_lossy()))
        .unwrap_or_else(|| "steered".into());
    let mut scene = body_character(name, skeleton, vec![("steer".into(), first)], vec![note])?;
    scene.steer = Some(Arc::new(Steering {
        db,
        controller: std::sync::Mutex::new(controller),
        walk,
        run,
    }));
    Ok(scene)
}

/// A motion graph written by `osteon graph`: a minute walked through it (seed 0) in
/// a body generated around its skeleton.
fn graph_walk(
    name: String,
    path: &Path,
    bytes: &[u8],
    options: &LoadOptions,
) -> Result<Scene, String> {
    let text =
        std::str::from_utf8(bytes).map_err(|_| format!("{}: not UTF-8 text", path.display()))?;
    let (graph, clips) =
        osteon::motion::file::from_json(text, path, &options.bvh).map_err(|e| e.to_string())?;
    let (walk, report) = osteon::motion::synth::walk(&graph, &clips, 60.0, 0)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let note = format!(
        "a minute walked through the motion graph (seed 0): {} stretches of its {} clips, {} transitions",
        report.segments.len(),
        clips.len(),
        report.transitions.len()
    );
    let skeleton = walk.skeleton().clone();
    body_character(
        name,
        skeleton,
        vec![("walk (seed 0)".into(), walk)],
        vec![note],
    )
}

fn first_skin(g: Gltf) -> Option<osteon::io::gltf::Skin> {
    g.skins.into_iter().next()
}

fn gltf_character(name: String, g: Gltf) -> Result<Scene, String> {
    let notes = g.warnings.clone();
    let character = g
        .character()
        .and_then(|(m, s)| Some((m.clone(), m.weights.clone()?, s.clone())));
    if let Some((mesh, weights, skin)) = character {
        let clips = skin
            .animations
            .iter()
            .map(|a| (a.name.clone(), a.clip.clone()))
            .collect();
        let look = base_color(&g, &mesh);
        let index = g
            .meshes
            .iter()
            .position(|m| m.skin.is_some() && m.weights.is_some())
            .expect("the character's mesh");
        let morph = Morph::of(&g, index).map_err(|e| format!("{name}: {e}"))?;
        let mut scene = Scene::new(
            name,
            skin.skeleton,
            Some((mesh.mesh, weights)),
            skin.inverse_bind,
            skin.root_transform,
            clips,
            notes,
        )?;
        scene.look = look;
        return Ok(scene.with_morph(morph).with_wrinkles().with_lattice());
    }
    if g.skins.is_empty() {
        // A still mesh, the first with blend shapes if any (a face, a mesh sequence),
        // playing its weights animations.
        let index = g
            .meshes
            .iter()
            .position(|m| !m.morph_targets.is_empty())
            .unwrap_or(0);
        let mesh = g
            .meshes
            .get(index)
            .ok_or_else(|| format!("{name}: no skin and no mesh to show"))?;
        let mut m = mesh.mesh.clone();
        for p in &mut m.positions {
            *p = mesh.transform.transform_point3(*p);
        }
        let mut morph = Morph::of(&g, index).map_err(|e| format!("{name}: {e}"))?;
        if let Some(mo) = morph.as_mut().and_then(Arc::get_mut) {
            // Deltas are vectors: the node's transform turns them, without its
            // translation (normals by the inverse transpose).
            let normal = osteon::glam::Mat3::from_mat4(mesh.transform)
                .inverse()
                .transpose();
            for t in &mut mo.targets {
                for d in &mut t.positions {
                    *d = mesh.transform.transform_vector3(*d);
                }
                for d in &mut t.normals {
                    *d = normal * *d;
                }
            }
            mo.sparse = osteon::deform::MorphTargets::from_dense(m.num_vertices(), &mo.targets)
                .map_err(|e| e.to_string())?;
        }
        let clips = morph.as_ref().map_or(Vec::new(), |mo| morph_clips(mo, &g));
        let scene = still_mesh_with(name, m, clips, notes)?;
        return Ok(scene.with_morph(morph));
    }
    let skin = first_skin(g).expect("checked above");
    let clips = skin
        .animations
        .iter()
        .map(|a| (a.name.clone(), a.clip.clone()))
        .collect();
    body_character(name, skin.skeleton, clips, notes)
}

/// A skeleton with no mesh: a body around its rest pose, weighted by distance at once
/// (a few hundredths of a second) so that the page can draw it; bone heat, several
/// times slower, follows in [`Scene::refined`].
fn body_character(
    name: String,
    skeleton: Skeleton,
    clips: Vec<(String, Clip)>,
    mut notes: Vec<String>,
) -> Result<Scene, String> {
    let t = std::time::Instant::now();
    let mesh = osteon::rig::body(&skeleton, &BodyOptions::default())
        .map_err(|e| format!("{name}: {e}"))?;
    let joints = osteon::rig::rest_positions(&skeleton);
    let weights = osteon::rig::distance_weights_at(&mesh, &skeleton, &joints, 4.0, 4)
        .map_err(|e| format!("{name}: {e}"))?;
    notes.push(format!(
        "generated body: {} vertices in {:.2} s, weighted by distance until bone heat is solved (after the page's first frame)",
        mesh.num_vertices(),
        t.elapsed().as_secs_f64()
    ));
    let mut scene = Scene::at_rest(name, skeleton, mesh, weights, clips, notes)?
        .with_wrinkles()
        .with_lattice();
    scene.refining = true;
    Ok(scene)
}

fn obj_character(name: String, mesh: Mesh, options: &LoadOptions) -> Result<Scene, String> {
    let Some(path) = &options.skeleton else {
        return still_mesh(name, mesh, vec![]);
    };
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (skeleton, clips) = match extension(path).as_str() {
        "bvh" => {
            let bvh = parse_bvh(&bytes, &options.bvh).map_err(|e| e.in_file(path).to_string())?;
            (
                bvh.clip.skeleton().clone(),
                vec![("motion".into(), bvh.clip)],
            )
        }
        "glb" | "gltf" => {
            let g = parse_gltf(&bytes, path.parent())
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let skin = first_skin(g).ok_or_else(|| format!("{}: no skin", path.display()))?;
            let clips = skin
                .animations
                .into_iter()
                .map(|a| (a.name, a.clip))
                .collect();
            (skin.skeleton, clips)
        }
        _ => {
            return Err(format!(
                "{}: a skeleton is a BVH or glTF file",
                path.display()
            ))
        }
    };
    let joints = osteon::rig::rest_positions(&skeleton);
    osteon::rig::check_overlap(&mesh, &joints)
        .map_err(|m| format!("{name} and {}: {m}", path.display()))?;
    let t = std::time::Instant::now();
    let weights = match options.weights {
        WeightMethod::Heat => {
            osteon::rig::heat_weights_at(&mesh, &skeleton, &joints, &HeatOptions::default())
                .map_err(|e| format!("{name}: {e}"))?
                .0
        }
        WeightMethod::Distance => {
            osteon::rig::distance_weights_at(&mesh, &skeleton, &joints, 4.0, 4)
                .map_err(|e| format!("{name}: {e}"))?
        }
    };
    let note = format!(
        "weights by {} in {:.2} s",
        match options.weights {
            WeightMethod::Heat => "bone heat",
            WeightMethod::Distance => "distance",
        },
        t.elapsed().as_secs_f64()
    );
    Scene::at_rest(name, skeleton, mesh, weights, clips, vec![note])
}

/// A mesh with nothing to move it: one joint at the origin holding every vertex.
fn still_mesh(name: String, mesh: Mesh, notes: Vec<String>) -> Result<Scene, String> {
    still_mesh_with(name, mesh, vec![], notes)
}

/// The one joint a still mesh hangs on.
fn still_skeleton() -> Skeleton {
    Skeleton::new(vec![JointDef::new("root", None, Vec3::ZERO)]).expect("one root joint")
}

/// A still mesh on one joint, with `clips` of that joint (what times its morphs).
fn still_mesh_with(
    name: String,
    mesh: Mesh,
    clips: Vec<(String, Clip)>,
    notes: Vec<String>,
) -> Result<Scene, String> {
    let influences = vec![vec![(0u32, 1.0f32)]; mesh.num_vertices()];
    let weights = SkinWeights::from_influences(1, 1, influences).map_err(|e| e.to_string())?;
    Scene::at_rest(name, still_skeleton(), mesh, weights, clips, notes)
}

/// A still clip for each of the file's animations that moves the mesh's weights, as
/// long as the animation, at its own rate (the viewer resamples to 60 fps).
fn morph_clips(m: &Morph, g: &Gltf) -> Vec<(String, Clip)> {
    let scene = osteon::deform::scene::Scene::new(g);
    let mut out: Vec<(String, Clip)> = Vec::new();
    for (name, _) in &m.tracks {
        if out.iter().any(|(n, _)| n == name) {
            continue;
        }
        let (duration, fps) = match &scene {
            Ok(s) => (s.duration(name), s.fps(name)),
            Err(_) => continue,
        };
        let frames = osteon::deform::sequence::sample_count(duration, fps);
        let sk = still_skeleton();
        let clip = Clip::new(
            sk,
            1.0 / fps,
            vec![osteon::glam::Quat::IDENTITY; frames],
            vec![Vec3::ZERO; frames],
        );
        if let Ok(c) = clip {
            out.push((name.clone(), c));
        }
    }
    out
}

/// An edit of one frame the page asks for (see [`Scene::posed`]).
#[derive(Debug, Clone, Copy)]
pub struct Edit<'a> {
    pub start: Option<&'a [osteon::glam::Quat]>,
    pub turns: &'a [(usize, osteon::glam::Quat)],
    pub drags: &'a [(usize, Vec3)],
    pub pins: &'a [usize],
    pub method: osteon::ik::Method,
}

/// An edited frame as the page draws it.
#[derive(Debug, Clone)]
pub struct Posed {
    pub rotations: Vec<osteon::glam::Quat>,
    pub positions: Vec<f32>,
    pub palette: Vec<f32>,
}

impl Scene {
    /// A mesh modelled around the skeleton's rest pose: bind matrices from it, nothing
    /// above the skeleton.
    fn at_rest(
        name: String,
        skeleton: Skeleton,
        mesh: Mesh,
        weights: SkinWeights,
        clips: Vec<(String, Clip)>,
        notes: Vec<String>,
    ) -> Result<Scene, String> {
        let ib = rest_inverse_bind(&skeleton);
        Scene::new(
            name,
            skeleton,
            Some((mesh, weights)),
            ib,
            Mat4::IDENTITY,
            clips,
            notes,
        )
    }

    /// This scene with its generated body weighted by bone heat (it was by distance,
    /// `refining`); the same scene, done refining, if heat fails or there is nothing
    /// to refine (the distance weights stay, and a note says why).
    pub fn refined(&self) -> Scene {
        let mut notes = self.notes.clone();
        let mut weights = self.weights.clone();
        if let (true, Some(mesh)) = (self.refining, &self.mesh) {
            let t = std::time::Instant::now();
            let joints = osteon::rig::rest_positions(&self.skeleton);
            let heat = HeatOptions::default();
            match osteon::rig::heat_weights_at(mesh, &self.skeleton, &joints, &heat) {
                Ok((w, report)) => {
                    notes.push(format!(
                        "weights by bone heat in {:.2} s",
                        t.elapsed().as_secs_f64()
                    ));
                    if report.blind_vertices > 0 {
                        notes.push(format!(
                            "{} vertices see no bone (weighted by distance)",
                            report.blind_vertices
                        ));
                    }
                    weights = Some(w);
                }
                Err(e) => notes.push(format!("bone heat failed ({e}): weights by distance")),
            }
        }
        // The wrinkles' amplitudes follow the new weights.
        let mut s = self.settled(weights, notes);
        if s.wrinkling.take().is_some() {
            s = s.with_wrinkles();
        }
        s
    }

    /// This scene with `weights` and `notes`, done refining.
    pub fn settled(&self, weights: Option<SkinWeights>, notes: Vec<String>) -> Scene {
        Scene {
            name: self.name.clone(),
            skeleton: self.skeleton.clone(),
            mesh: self.mesh.clone(),
            weights,
            inverse_bind: self.inverse_bind.clone(),
            root: self.root,
            clips: self.clips.clone(),
            notes,
            refining: false,
            look: self.look.clone(),
            steer: self.steer.clone(),
            morph: self.morph.clone(),
            wrinkling: self.wrinkling.clone(),
            lattice: self.lattice.clone(),
            // New weights, new centres and volumes.
            prepared: Default::default(),
            volumes: Default::default(),
            springs: Default::default(),
        }
    }

    fn new(
        name: String,
        skeleton: Skeleton,
        mesh: Option<(Mesh, SkinWeights)>,
        inverse_bind: Vec<Mat4>,
        root: Mat4,
        mut clips: Vec<(String, Clip)>,
        notes: Vec<String>,
    ) -> Result<Scene, String> {
        let (mesh, weights) = match mesh {
            Some((mut m, w)) => {
                w.validate(skeleton.len())
                    .map_err(|e| format!("{name}: skin weights: {e}"))?;
                if m.normals.len() != m.num_vertices() {
                    m.compute_normals();
                }
                (Some(m), Some(w))
            }
            None => (None, None),
        };
        if clips.is_empty() {
            clips.push(("rest pose".into(), rest_clip(&skeleton)?));
        }
        let mut scene = Scene {
            name,
            skeleton,
            mesh,
            weights,
            inverse_bind,
            root,
            clips: Arc::new(vec![]),
            notes,
            refining: false,
            look: None,
            steer: None,
            morph: None,
            wrinkling: None,
            lattice: None,
            prepared: Default::default(),
            volumes: Default::default(),
            springs: Default::default(),
        };
        let served = clips
            .into_iter()
            .map(|(n, c)| scene.serve(n, c))
            .collect::<Result<Vec<_>, _>>()?;
        scene.clips = Arc::new(served);
        Ok(scene)
    }

    /// One pose's world joint positions (pushed to `positions`) and palette (`pal`, and
    /// split into its dual quaternion and scale parts in `dq`).
    fn pose_palette(
        &self,
        pose: osteon::PoseRef<'_>,
        model: &mut [Mat4],
        pal: &mut [Mat4],
        dq: &mut DqsPalette,
        positions: &mut Vec<f32>,
    ) -> Result<(), String> {
        forward_kinematics(&self.skeleton, pose, model).map_err(|e| e.to_string())?;
        for m in model.iter() {
            positions
                .extend_from_slice(&self.root.transform_point3(m.w_axis.truncate()).to_array());
        }
        palette(&self.root, model, &self.inverse_bind, pal).map_err(|e| e.to_string())?;
        dq.update(pal);
        Ok(())
    }

    /// Frame `frame` of clip `clip` (or `edit.start`, local rotations of an edit in
    /// progress) edited: each of `edit.turns` (a joint and a rotation in the page's
    /// world) turns a joint about itself (forward kinematics editing, a gizmo), then
    /// each of `edit.drags` (a joint and a point in the page's world, above the
    /// skeleton's root transform) moves the chain from the joint up to its nearest
    /// ancestor in `edit.pins` (which turns but stays where it is) or, with none,
    /// [`osteon::ik::default_chain`]'s. The skeleton's degrees of freedom hold (a
    /// one-channel BVH joint is a hinge). Returns what the page draws: the pose's local
    /// rotations, its joint positions (3J) and palette (in the clip's texel layout).
    pub fn posed(&self, clip: usize, frame: usize, edit: &Edit<'_>) -> Result<Posed, String> {
        let Edit {
            start,
            turns,
            drags,
            pins,
            method,
        } = *edit;
        let served = self.clips.get(clip).ok_or("no such clip")?;
        let c = &served.clip;
        if frame >= c.num_frames() {
            return Err(format!(
                "frame {frame}: the clip has {} frames",
                c.num_frames()
            ));
        }
        let sk = &self.skeleton;
        let mut pose = Pose {
            rotations: c.frame(frame).rotations.to_vec(),
            translations: c.frame(frame).translations.to_vec(),
            scales: c.frame(frame).scales.to_vec(),
        };
        if let Some(start) = start {
            if start.len() != sk.len() || start.iter().any(|q| !q.is_finite()) {
                return Err(format!(
                    "an edit starts from {} finite rotations, found {}",
                    sk.len(),
                    start.len()
                ));
            }
            pose.rotations.copy_from_slice(start);
        }
        let to_model = self.root.inverse();
        let limits = osteon::ik::Limits::from_skeleton(sk);
        // A rotation in the page's world, in the skeleton's model space.
        let (_, root_turn, _) = self.root.to_scale_rotation_translation();
        for &(joint, by) in turns {
            let by = root_turn.inverse() * by * root_turn;
            let limit = limits.joint(joint.min(sk.len().saturating_sub(1)));
            osteon::ik::turn_joint(sk, &mut pose, joint, by, limit).map_err(|e| e.to_string())?;
        }
        let options = osteon::ik::SolveOptions {
            method,
            tolerance: 1e-5 * osteon::rig::rest_size(sk),
            iterations: 100,
            ..Default::default()
        };
        for &(joint, at) in drags {
            if joint >= sk.len() || !at.is_finite() {
                return Err(format!(
                    "joint {joint} or its point {at} is not one to drag"
                ));
            }
            let chain = osteon::ik::chain_to_pins(sk, joint, pins).map_err(|e| e.to_string())?;
            // The skeleton's own degrees of freedom (a one-channel BVH joint is a
            // hinge), so that the pose can be written back as the file has it.
            let mut solver = osteon::ik::ChainSolver::new(sk, chain, Some(&limits))
                .map_err(|e| e.to_string())?;
            solver
                .solve(sk, &mut pose, to_model.transform_point3(at), &options)
                .map_err(|e| e.to_string())?;
        }
        self.drawn(pose, served.texels)
    }

    /// What the page draws for `pose`: its local rotations, joint positions (3J) and
    /// palette in the `texels` layout.
    fn drawn(&self, pose: Pose, texels_a_joint: usize) -> Result<Posed, String> {
        let j = self.skeleton.len();
        let (mut model, mut pal) = (vec![Mat4::IDENTITY; j], vec![Mat4::IDENTITY; j]);
        let mut dq = DqsPalette::default();
        let mut positions = Vec::with_capacity(3 * j);
        self.pose_palette(pose.as_ref(), &mut model, &mut pal, &mut dq, &mut positions)?;
        let rigid = texels_a_joint == RIGID_TEXELS;
        let mut texels = Vec::with_capacity(j * texels_a_joint * 4);
        for ((m, q), s) in pal.iter().zip(dq.rigid()).zip(dq.scale()) {
            push_texels(m, q, s, rigid, &mut texels);
        }
        Ok(Posed {
            rotations: pose.rotations,
            positions,
            palette: texels,
        })
    }

    /// `frames` frames of the steered character (1/60 s each) with the stick at
    /// `stick` (a direction on the floor, the page's world, length up to 1) and
    /// running or not: the last frame as the page draws it.
    pub fn steered(&self, stick: [f32; 2], run: bool, frames: usize) -> Result<Posed, String> {
        let st = self
            .steer
            .as_ref()
            .ok_or("this scene is not steered (osteon view --steer)")?;
        let mut v = osteon::glam::Vec3::new(stick[0], 0.0, stick[1]);
        if !v.is_finite() || frames == 0 || frames > 120 {
            return Err(format!(
                "a stick of finite values and 1 to 120 frames, found {stick:?} and {frames}"
            ));
        }
        v = v.clamp_length_max(1.0) * if run { st.run } else { st.walk };
        // The page's world is the skeleton's model space under `root` (identity for a
        // generated body).
        let v = self.root.inverse().transform_vector3(v);
        let served = self.clips.first().ok_or("no clip")?;
        let c = &served.clip;
        let mut pose = Pose {
            rotations: c.frame(0).rotations.to_vec(),
            translations: c.frame(0).translations.to_vec(),
            scales: Vec::new(),
        };
        {
            let mut ctl = st.controller.lock().map_err(|_| "the controller failed")?;
            let steer = osteon::motion::Steer {
                velocity: v,
                facing: None,
            };
            for _ in 0..frames {
                ctl.step(&st.db, &steer, &mut pose.rotations, &mut pose.translations);
            }
        }
        self.drawn(pose, served.texels)
    }
    /// The scene with `rotations` set as a key of clip `clip` at `frame`, blended into
    /// the `span` frames on each side (the weight eases from 1 at the key to 0, by
    /// smoothstep and slerp), the clip served again.
    pub fn keyed(
        &self,
        clip: usize,
        frame: usize,
        rotations: &[osteon::glam::Quat],
        span: usize,
    ) -> Result<Scene, String> {
        let served = self.clips.get(clip).ok_or("no such clip")?;
        if rotations.iter().any(|q| !q.is_finite()) {
            return Err("a key needs finite rotations".into());
        }
        let c = served
            .clip
            .with_key(frame, rotations, span)
            .map_err(|e| e.to_string())?;
        let mut edited = Some(c);
        let clips = self
            .clips
            .iter()
            .enumerate()
            .map(
                |(i, s)| match if i == clip { edited.take() } else { None } {
                    Some(c) => self.serve(s.name.clone(), c),
                    None => Ok(s.clone()),
                },
            )
            .collect::<Result<Vec<_>, _>>()?;
        let mut scene = self.settled(self.weights.clone(), self.notes.clone());
        scene.refining = self.refining;
        scene.clips = Arc::new(clips);
        Ok(scene)
    }

    /// Clip `clip` as BVH text (as served: at the viewer's frame rate; a glTF clip gets
    /// position channels on its roots and three rotation channels a joint).
    pub fn clip_bvh(&self, clip: usize) -> Option<Vec<u8>> {
        let c = &self.clips.get(clip)?.clip;
        let c = osteon::io::bvh::with_bvh_channels(c, [Axis::Z, Axis::X, Axis::Y]);
        let mut out = Vec::new();
        osteon::io::bvh::write_bvh_to(&mut out, &c).ok()?;
        Some(out)
    }

    /// Clip `clip` with the character (its mesh and weights, when it has them) as GLB:
    /// the edited clip out to Blender or an engine.
    pub fn clip_glb(&self, clip: usize) -> Option<Vec<u8>> {
        let c = self.clips.get(clip)?;
        let clips = [(c.name.as_str(), &c.clip)];
        let out = osteon::io::gltf::GltfOutput {
            mesh: self.mesh.as_ref().zip(self.weights.as_ref()),
            inverse_bind: Some(&self.inverse_bind),
            root_transform: self.root,
            ..osteon::io::gltf::GltfOutput::skeleton(&self.skeleton, &clips)
        };
        osteon::io::gltf::gltf_bytes(&out, true).ok()
    }

    /// Model matrices of every joint in frame `frame` of `clip`, with the root transform.
    fn world(&self, clip: &Clip, frame: usize, out: &mut [Mat4]) {
        forward_kinematics(&self.skeleton, clip.frame(frame), out)
            .expect("a clip matches its skeleton");
        for m in out.iter_mut() {
            *m = self.root * *m;
        }
    }

    fn serve(&self, name: String, clip: Clip) -> Result<ServedClip, String> {
        let j = self.skeleton.len();
        let mut clip = clip;
        if clip.num_frames() > 1 && clip.fps() < 59.0 {
            // Fitted: the served clip keeps the duration and ends on the last key.
            clip = clip
                .resample_fitted(60.0)
                .map_err(|e| format!("{name}: {e}"))?;
        }
        let bytes = clip.num_frames() * j * (3 + 4 * SCALED_TEXELS) * 4;
        if bytes > FRAME_BYTES_BUDGET {
            let fps = 0.99 * clip.fps() * FRAME_BYTES_BUDGET as f64 / bytes as f64;
            clip = clip
                .resample_fitted(fps)
                .map_err(|e| format!("{name}: {e}"))?;
        }
        let frames = clip.num_frames();
        let mut model = vec![Mat4::IDENTITY; j];
        let mut pal = vec![Mat4::IDENTITY; j];
        let mut positions = Vec::with_capacity(frames * j * 3);
        // Every frame's palette, split once: the texel layout waits on whether any
        // frame has a scale part.
        let (mut mats, mut dqs, mut scales) = (
            Vec::with_capacity(frames * j),
            Vec::with_capacity(frames * j),
            Vec::with_capacity(frames * j),
        );
        let mut dq = DqsPalette::default();
        let mut rigid = true;
        for f in 0..frames {
            self.pose_palette(clip.frame(f), &mut model, &mut pal, &mut dq, &mut positions)
                .map_err(|e| format!("{name}: {e}"))?;
            rigid &= dq.is_rigid();
            mats.extend_from_slice(&pal);
            dqs.extend_from_slice(dq.rigid());
            scales.extend_from_slice(dq.scale());
        }
        let texels = if rigid { RIGID_TEXELS } else { SCALED_TEXELS };
        let mut palette_data = Vec::with_capacity(frames * j * texels * 4);
        for ((m, q), s) in mats.iter().zip(&dqs).zip(&scales) {
            push_texels(m, q, s, rigid, &mut palette_data);
        }
        Ok(ServedClip {
            control: self.frame_control(&clip)?,
            amplitudes: self.frame_amplitudes(&clip)?,
            weights: self.frame_weights(&name, &clip),
            name,
            clip,
            positions,
            palette: palette_data,
            texels,
        })
    }

    /// The morph weights of every frame of `clip` (named `name`), or nothing when the
    /// mesh has no targets or the animation no weights track.
    fn frame_weights(&self, name: &str, clip: &Clip) -> Vec<f32> {
        match &self.morph {
            Some(m) if m.tracks.iter().any(|(n, _)| n == name) => (0..clip.num_frames())
                .flat_map(|f| m.weights_at(name, f as f64 * clip.frame_time()))
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The scene's mesh rigged to its skeleton, when it has both.
    fn rig(&self) -> Option<Rig<'_>> {
        Some(Rig {
            mesh: self.mesh.as_ref()?,
            weights: self.weights.as_ref()?,
            skeleton: &self.skeleton,
            inverse_bind: &self.inverse_bind,
            root: self.root,
        })
    }

    /// `f(palette)` for every frame of `clip`, in order.
    fn each_palette(
        &self,
        clip: &Clip,
        mut f: impl FnMut(&[Mat4]) -> Result<(), String>,
    ) -> Result<(), String> {
        let j = self.skeleton.len();
        let (mut model, mut pal) = (vec![Mat4::IDENTITY; j], vec![Mat4::IDENTITY; j]);
        for k in 0..clip.num_frames() {
            forward_kinematics(&self.skeleton, clip.frame(k), &mut model)
                .map_err(|e| e.to_string())?;
            palette(&self.root, &model, &self.inverse_bind, &mut pal).map_err(|e| e.to_string())?;
            f(&pal)?;
        }
        Ok(())
    }

    /// Frame `frame` of served clip `clip`, when there is one.
    fn served_frame(&self, clip: usize, frame: usize) -> Option<osteon::PoseRef<'_>> {
        let c = &self.clips.get(clip)?.clip;
        (frame < c.num_frames()).then(|| c.frame(frame))
    }

    /// This scene with each served clip remade by `f` (what a deformer adds to them).
    fn reserved(mut self, f: impl Fn(&Scene, &ServedClip) -> ServedClip) -> Scene {
        let clips: Vec<ServedClip> = self.clips.iter().map(|c| f(&self, c)).collect();
        self.clips = Arc::new(clips);
        self
    }

    /// Every frame's lattice control points (3C f32 a frame), skinned by the frame's
    /// palette.
    fn frame_control(&self, clip: &Clip) -> Result<Vec<f32>, String> {
        let Some(l) = &self.lattice else {
            return Ok(Vec::new());
        };
        let mut control = vec![Vec3::ZERO; l.lattice.num_control()];
        let mut out = Vec::with_capacity(clip.num_frames() * control.len() * 3);
        self.each_palette(clip, |pal| {
            l.control(pal, &mut control).map_err(|e| e.to_string())?;
            out.extend(control.iter().flat_map(|p| p.to_array()));
            Ok(())
        })?;
        Ok(out)
    }

    /// This scene with a lattice around its bind mesh (six cells along its longest
    /// side, as many of that size as fit along the others, one at least), when it is
    /// skinned to more than one joint; each clip's control points computed.
    fn with_lattice(mut self) -> Scene {
        if self.skeleton.len() < 2 {
            return self;
        }
        let Some((lo, hi)) = self.mesh.as_ref().and_then(|m| m.bounds()) else {
            return self;
        };
        let size = hi - lo;
        let cell = size.max_element() / 6.0;
        let divisions = size
            .to_array()
            .map(|x| ((x / cell).round() as usize).clamp(1, 6));
        let Some(Ok(l)) = self
            .rig()
            .map(|rig| osteon::deform::SkinnedLattice::around_rig(&rig, divisions))
        else {
            return self;
        };
        self.lattice = Some(Arc::new(l));
        self.reserved(|s, c| ServedClip {
            control: s.frame_control(&c.clip).unwrap_or_default(),
            ..c.clone()
        })
    }

    /// Frame `frame` of clip `clip` through the lattice on the CPU (the page's
    /// lattice checked against it).
    pub fn through_lattice(&self, clip: usize, frame: usize) -> Option<Vec<Vec3>> {
        let l = self.lattice.as_ref()?;
        let pose = self.served_frame(clip, frame)?;
        Some(l.deform_rig(&self.rig()?, pose).ok()?.positions)
    }

    /// Every frame's wrinkle amplitudes: the needed vertices skinned by the core's LBS
    /// (the same kernel as the CPU reference), the rest left at zero.
    fn frame_amplitudes(&self, clip: &Clip) -> Result<Vec<f32>, String> {
        let (Some(w), Some(mesh)) = (&self.wrinkling, &self.mesh) else {
            return Ok(Vec::new());
        };
        let rest: Vec<Vec3> = w
            .needed
            .iter()
            .map(|&v| mesh.positions[v as usize])
            .collect();
        let normals: Vec<Vec3> = w.needed.iter().map(|&v| mesh.normals[v as usize]).collect();
        let (mut p, mut n) = (vec![Vec3::ZERO; rest.len()], vec![Vec3::ZERO; rest.len()]);
        let (mut full_p, mut full_n) = (
            vec![Vec3::ZERO; mesh.num_vertices()],
            vec![Vec3::ZERO; mesh.num_vertices()],
        );
        let mut out = Vec::with_capacity(clip.num_frames() * w.wrinkles.len());
        self.each_palette(clip, |pal| {
            osteon::skin::lbs(
                pal,
                &w.needed_weights,
                &rest,
                &normals,
                &mut p,
                &mut n,
                osteon::skin::NormalMode::Cofactor,
            )
            .map_err(|e| e.to_string())?;
            for (k, &v) in w.needed.iter().enumerate() {
                full_p[v as usize] = p[k];
                full_n[v as usize] = n[k];
            }
            let a = w.wrinkles.amplitudes(&full_p, &full_n);
            out.extend(a.map_err(|e| e.to_string())?);
            Ok(())
        })?;
        Ok(out)
    }

    /// This scene with wrinkles across its elbows and knees (by name) that bend in
    /// its longest clip, when it has a mesh and some; each clip's amplitudes computed.
    fn with_wrinkles(mut self) -> Scene {
        let (Some(mesh), Some(weights)) = (&self.mesh, &self.weights) else {
            return self;
        };
        let Some(longest) = self.clips.iter().max_by_key(|c| c.clip.num_frames()) else {
            return self;
        };
        // The joints where the mesh was bound.
        let joints = osteon::rig::bind_positions(&self.inverse_bind);
        let Ok(mut list) = osteon::deform::wrinkles::from_spec(
            "auto",
            mesh,
            &self.skeleton,
            &joints,
            self.root,
            Some(&longest.clip),
        ) else {
            return self;
        };
        // As many as the page's shader holds.
        list.truncate(16);
        let Ok(wrinkles) = osteon::deform::Wrinkles::new(&mesh.positions, &list) else {
            return self;
        };
        let needed = wrinkles.needed_vertices();
        let Ok(needed_weights) = SkinWeights::from_influences(
            weights.k(),
            self.skeleton.len(),
            needed.iter().map(|&v| {
                weights
                    .vertex(v as usize)
                    .filter(|x| x.1 > 0.0)
                    .map(|(j, x)| (j as u32, x))
                    .collect()
            }),
        ) else {
            return self;
        };
        let note = format!(
            "{} wrinkle(s) across the bends (the wrinkles box raises them)",
            wrinkles.len()
        );
        if !self.notes.contains(&note) {
            self.notes.push(note);
        }
        self.wrinkling = Some(Arc::new(Wrinkling {
            strongest: wrinkles.strongest(),
            wrinkles,
            needed,
            needed_weights,
        }));
        self.reserved(|s, c| ServedClip {
            amplitudes: s.frame_amplitudes(&c.clip).unwrap_or_default(),
            ..c.clone()
        })
    }

    /// Frame `frame` of clip `clip` skinned on the CPU with the wrinkles raised (what
    /// the page's wrinkles are checked against).
    pub fn wrinkled(&self, clip: usize, frame: usize, method: Method) -> Option<Vec<Vec3>> {
        let w = self.wrinkling.as_ref()?;
        let pose = self.served_frame(clip, frame)?;
        let mut m = self.rig()?.deform(pose, method).ok()?;
        w.wrinkles.apply(&mut m.positions, &m.normals).ok()?;
        Some(m.positions)
    }

    /// This scene with blend shapes: each clip's weights sampled.
    fn with_morph(mut self, morph: Option<Arc<Morph>>) -> Scene {
        self.morph = morph;
        self.reserved(|s, c| ServedClip {
            weights: s.frame_weights(&c.name, &c.clip),
            ..c.clone()
        })
    }

    /// The morph weights of frame `frame` of clip `clip` (the defaults without a track).
    pub fn weights(&self, clip: usize, frame: usize) -> Option<Vec<f32>> {
        let m = self.morph.as_ref()?;
        let c = self.clips.get(clip)?;
        let t = m.defaults.len();
        Some(if c.weights.is_empty() {
            m.defaults.clone()
        } else {
            c.weights[frame * t..(frame + 1) * t].to_vec()
        })
    }

    /// One joint over a clip, for the joint panel: per frame its local translation
    /// (3), local rotation quaternion (4), rotation as Euler angles in degrees in the
    /// order of [`Scene::euler_axes`] (3), and world matrix, column-major (16).
    pub fn joint_track(&self, clip: usize, joint: usize) -> Option<Vec<f32>> {
        let c = &self.clips.get(clip)?.clip;
        if joint >= self.skeleton.len() {
            return None;
        }
        let axes = self.euler_axes(joint);
        let mut world = vec![Mat4::IDENTITY; self.skeleton.len()];
        let mut out = Vec::with_capacity(c.num_frames() * 26);
        let mut prev = [0.0f32; 3];
        for f in 0..c.num_frames() {
            let pose = c.frame(f);
            let (t, q) = (pose.translations[joint], pose.rotations[joint]);
            self.world(c, f, &mut world);
            let e = quat_to_euler_near(&axes, q, prev);
            prev = e;
            out.extend_from_slice(&t.to_array());
            out.extend_from_slice(&q.to_array());
            out.extend_from_slice(&e);
            out.extend_from_slice(&world[joint].to_cols_array());
        }
        Some(out)
    }

    /// The rotation order a joint's curves are plotted in: its BVH channels' order, or
    /// X, Y, Z for a joint that has none (glTF).
    pub fn euler_axes(&self, joint: usize) -> [Axis; 3] {
        let (axes, n) = self.skeleton.channels(joint).rotation_axes_array();
        if n == 3 {
            axes
        } else {
            [Axis::X, Axis::Y, Axis::Z]
        }
    }

    /// The bind mesh's centres of rotation (CoR's preparation),
    /// computed once; `None` without a skinned mesh.
    /// The volumes, fitted once: over the bind pose and up to 64 frames spread over
    /// the clips, so that they hold the mesh as the page plays it.
    pub fn bone_volumes(&self) -> Option<&osteon::volumes::BoneVolumes> {
        self.volumes
            .get_or_init(|| {
                let (mesh, weights) = (self.mesh.as_ref()?, self.weights.as_ref()?);
                let total: usize = self.clips.iter().map(|c| c.clip.num_frames()).sum();
                let every = total.div_ceil(64).max(1);
                let mut palettes = Vec::new();
                let mut k = 0usize;
                for c in self.clips.iter() {
                    self.each_palette(&c.clip, |pal| {
                        if k.is_multiple_of(every) {
                            palettes.push(pal.to_vec());
                        }
                        k += 1;
                        Ok(())
                    })
                    .ok()?;
                }
                let refs: Vec<&[Mat4]> = palettes.iter().map(|p| p.as_slice()).collect();
                osteon::volumes::fit(
                    &mesh.positions,
                    weights,
                    &self.inverse_bind,
                    &refs,
                    Default::default(),
                )
                .ok()
            })
            .as_ref()
    }

    /// The springs' offsets from the skinned mesh at frame `frame` of clip `clip`
    /// (3V; zero where the skin is not soft): the springs stepped from the clip's
    /// start at its frame time, on from the last frame asked when it is before this,
    /// from the nearest checkpoint before it when it is after.
    pub fn spring_offsets(&self, clip: usize, frame: usize) -> Option<Vec<Vec3>> {
        let (mesh, weights) = (self.mesh.as_ref()?, self.weights.as_ref()?);
        let c = &self.clips.get(clip)?.clip;
        if frame >= c.num_frames() {
            return None;
        }
        let mut slot = self.springs.lock().ok()?;
        let fresh = !matches!(slot.as_ref(), Some(s) if s.clip == clip);
        if fresh {
            let strength = osteon::deform::soft_parts(&self.skeleton, weights);
            let n = mesh.num_vertices();
            *slot = Some(Springs {
                clip,
                frame: 0,
                jiggle: osteon::deform::Jiggle::new(strength, Default::default()).ok()?,
                skinned: vec![Vec3::ZERO; n],
                shown: vec![Vec3::ZERO; n],
                checkpoints: Vec::new(),
                spacing: c.num_frames().div_ceil(CHECKPOINTS).max(8),
            });
        }
        let s = slot.as_mut()?;
        let dt = c.frame_time() as f32;
        // Back in time: from the last checkpoint at or before the frame (the state
        // after stepping it), else from rest.
        let mut start = if fresh { 0 } else { s.frame + 1 };
        if !fresh && frame < s.frame {
            let k = s.checkpoints.partition_point(|(f, _, _)| *f <= frame);
            match k.checked_sub(1).map(|k| &s.checkpoints[k]) {
                Some((f, jiggle, shown)) => {
                    s.jiggle.clone_from(jiggle);
                    s.shown.clone_from(shown);
                    start = f + 1;
                }
                None => {
                    let strength = osteon::deform::soft_parts(&self.skeleton, weights);
                    s.jiggle = osteon::deform::Jiggle::new(strength, Default::default()).ok()?;
                    start = 0;
                }
            }
        }
        // The skinned mesh of every frame stepped, and of the frame asked when a
        // checkpoint there leaves nothing to step.
        for f in start.min(frame)..=frame {
            let pal = self.frame_palette(clip, f)?;
            osteon::skin::lbs(
                &pal,
                weights,
                &mesh.positions,
                &[],
                &mut s.skinned,
                &mut [],
                osteon::skin::NormalMode::Rigid,
            )
            .ok()?;
            if f < start {
                continue;
            }
            s.jiggle.step(&s.skinned, dt, &mut s.shown).ok()?;
            let last = s.checkpoints.last().map(|c| c.0);
            if f % s.spacing == 0 && last.is_none_or(|l| l < f) {
                s.checkpoints.push((f, s.jiggle.clone(), s.shown.clone()));
            }
        }
        s.frame = frame;
        Some(
            s.shown
                .iter()
                .zip(&s.skinned)
                .map(|(a, b)| *a - *b)
                .collect(),
        )
    }

    /// Frame `frame` of clip `clip`'s skinning palette.
    pub fn frame_palette(&self, clip: usize, frame: usize) -> Option<Vec<Mat4>> {
        self.rig()?.palette(self.served_frame(clip, frame)?).ok()
    }

    /// The joint whose volume the ray (scene coordinates) meets first at that frame,
    /// and how far along the ray.
    pub fn pick(
        &self,
        clip: usize,
        frame: usize,
        origin: Vec3,
        dir: Vec3,
    ) -> Option<Option<(usize, f32)>> {
        let vols = self.bone_volumes()?;
        let pal = self.frame_palette(clip, frame)?;
        let mut tree = osteon::volumes::CapsuleTree::default();
        vols.pose_into(&pal, &mut tree).ok()?;
        if dir.normalize_or_zero() == Vec3::ZERO {
            return None;
        }
        Some(
            tree.pick(origin, dir, f32::INFINITY)
                .map(|h| (h.joint, h.t)),
        )
    }

    /// What `method` computes once from the bind mesh (CoR, delta mush, direct delta
    /// mush), made on the first request; `None` for a method without.
    pub fn prepared(&self, method: Method) -> Option<&osteon::skin::Prepared> {
        let cell = match method {
            Method::Cor => &self.prepared[0],
            Method::DeltaMush => &self.prepared[1],
            Method::DirectDeltaMush => &self.prepared[2],
            Method::Lbs | Method::Dqs => return None,
        };
        cell.get_or_init(|| {
            osteon::skin::Prepared::new(self.mesh.as_ref()?, self.weights.as_ref()?, method).ok()
        })
        .as_ref()
    }

    /// The mesh skinned on the CPU by the core's kernels at a frame of a clip, its
    /// positions and normals: what the GPU shaders are checked against, and what the
    /// page draws for the methods it has no shader for (delta mush, direct delta
    /// mush).
    pub fn skinned(
        &self,
        clip: usize,
        frame: usize,
        method: Method,
    ) -> Option<(Vec<Vec3>, Vec<Vec3>)> {
        let c = &self.clips.get(clip)?.clip;
        if frame >= c.num_frames() {
            return None;
        }
        let morphed = match (&self.morph, self.mesh.as_ref()) {
            (Some(m), Some(mesh)) => Some(
                osteon::deform::morph_mesh(mesh, &m.sparse, &self.weights(clip, frame)?).ok()?,
            ),
            _ => None,
        };
        let rig = Rig {
            mesh: morphed.as_ref().or(self.mesh.as_ref())?,
            weights: self.weights.as_ref()?,
            skeleton: &self.skeleton,
            inverse_bind: &self.inverse_bind,
            root: self.root,
        };
        let prepared = match method {
            Method::Lbs | Method::Dqs => None,
            _ => Some(self.prepared(method)?),
        };
        let m = rig.deform_with(c.frame(frame), method, prepared).ok()?;
        Some((m.positions, m.normals))
    }

    /// The bounding box of every joint over every clip: where the character goes (the
    /// bind mesh may be elsewhere: a BVH's rest pose stands at the origin).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for c in self.clips.iter() {
            for p in c.positions.chunks_exact(3) {
                let p = Vec3::new(p[0], p[1], p[2]);
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        if !lo.is_finite() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        (lo, hi)
    }
}

/// A joint's palette entry as the page's texture holds it: the LBS matrix's three rows,
/// the dual quaternion, and the scale part's rows when the clip is not rigid.
fn push_texels(m: &Mat4, q: &osteon::math::DualQuat, s: &Mat4, rigid: bool, out: &mut Vec<f32>) {
    let t = m.transpose();
    for row in [t.x_axis, t.y_axis, t.z_axis] {
        out.extend_from_slice(&row.to_array());
    }
    out.extend_from_slice(&q.real.to_array());
    out.extend_from_slice(&q.dual.to_array());
    if !rigid {
        let s = s.transpose();
        for row in [s.x_axis, s.y_axis, s.z_axis] {
            out.extend_from_slice(&row.to_array());
        }
    }
}

/// One frame: the skeleton at rest.
fn rest_clip(skeleton: &Skeleton) -> Result<Clip, String> {
    let rest = Pose::rest(skeleton);
    Clip::new(
        skeleton.clone(),
        1.0 / 30.0,
        rest.rotations.clone(),
        rest.translations.clone(),
    )
    .map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use osteon::glam::Quat;

    fn walker_scene() -> Scene {
        let clip = osteon::builtin::walker();
        body_character(
            "walker".into(),
            clip.skeleton().clone(),
            vec![("walk".into(), clip)],
            vec![],
        )
        .unwrap()
    }

    #[test]
    fn palette_texels_hold_the_core_palette() {
        let s = walker_scene();
        let c = &s.clips[0];
        assert_eq!(c.texels, RIGID_TEXELS);
        let j = s.skeleton.len();
        let f = c.clip.num_frames() / 2;
        // Recompute one joint's palette matrix from scratch: P_j B_j^-1.
        let mut model = vec![Mat4::IDENTITY; j];
        forward_kinematics(&s.skeleton, c.clip.frame(f), &mut model).unwrap();
        for joint in [0, 5, j - 1] {
            let m = model[joint] * s.inverse_bind[joint];
            let at = (f * j + joint) * c.texels * 4;
            let rows = &c.palette[at..at + 12];
            for r in 0..3 {
                for col in 0..4 {
                    let want = m.col(col)[r];
                    assert!((rows[r * 4 + col] - want).abs() < 1e-5, "{joint} {r} {col}");
                }
            }
            // The dual quaternion's real part is the rotation of that matrix.
            let q = Quat::from_slice(&c.palette[at + 12..at + 16]);
            let r = Quat::from_mat4(&m);
            assert!(q.dot(r).abs() > 1.0 - 1e-5);
            // World joint positions are the model matrices' translations.
            let p = &c.positions[(f * j + joint) * 3..][..3];
            assert!((Vec3::from_slice(p) - model[joint].w_axis.truncate()).length() < 1e-5);
        }
    }

    #[test]
    fn generated_bodies_come_weighted_by_distance_then_by_bone_heat() {
        let s = walker_scene();
        assert!(s.refining);
        let j = s.skeleton.len();
        let joints = osteon::rig::rest_positions(&s.skeleton);
        let mesh = s.mesh.as_ref().unwrap();
        let distance =
            osteon::rig::distance_weights_at(mesh, &s.skeleton, &joints, 4.0, 4).unwrap();
        assert_eq!(s.weights.as_ref(), Some(&distance));
        let r = s.refined();
        assert!(!r.refining);
        let heat =
            osteon::rig::heat_weights_at(mesh, &s.skeleton, &joints, &HeatOptions::default())
                .unwrap()
                .0;
        assert_eq!(r.weights.as_ref(), Some(&heat));
        assert_ne!(heat, distance);
        heat.validate(j).unwrap();
        // The clips' poses and palettes stay (only the wrinkles' amplitudes follow the
        // weights); a refined scene refines no further.
        for (a, b) in s.clips.iter().zip(r.clips.iter()) {
            assert_eq!(
                (&a.positions, &a.palette, &a.control),
                (&b.positions, &b.palette, &b.control)
            );
        }
        assert_eq!(s.wrinkling.is_some(), r.wrinkling.is_some());
        assert!(r
            .notes
            .iter()
            .any(|n| n.starts_with("weights by bone heat")));
        assert_eq!(r.refined().weights, r.weights);
    }

    #[test]
    fn slow_clips_are_served_at_60_fps_or_more() {
        let clip = osteon::builtin::walker().resample(24.0).unwrap();
        let s = body_character(
            "w".into(),
            clip.skeleton().clone(),
            vec![("w".into(), clip.clone())],
            vec![],
        )
        .unwrap();
        let served = &s.clips[0].clip;
        assert!(served.fps() >= 60.0 - 1e-6 && served.fps() < 61.0);
        // The served clip ends on the last frame, not on the last whole 1/60 s.
        assert!((served.duration() - clip.duration()).abs() < 1e-9);
    }

    /// A motion graph file plays a minute walked through it.
    #[test]
    fn a_motion_graph_plays_a_walk() {
        // OSTEON_DATA, relative to the repository's root (as the other tests read it).
        let dir = std::env::var("OSTEON_DATA").unwrap_or_else(|_| "../shared/data".into());
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let dir = root.join(dir).join("bvh");
        if !dir.is_dir() {
            assert!(
                std::env::var("CI").ok().as_deref() != Some("true"),
                "no data in CI"
            );
            eprintln!("skipped: no {}", dir.display());
            return;
        }
        let names = ["walk_forward", "walk_and_turn_left"];
        let paths: Vec<std::path::PathBuf> = names
            .iter()
            .map(|n| dir.join(format!("games105_{n}.bvh")))
            .collect();
        let clips: Vec<Clip> = paths
            .iter()
            .map(|p| osteon::io::bvh::read_bvh(p).unwrap().clip)
            .collect();
        let o = osteon::motion::GraphOptions::default();
        let prepared = osteon::motion::MotionGraph::prepare(&clips, &o).unwrap();
        let g = osteon::motion::MotionGraph::build(&prepared, &o).unwrap();
        let names: Vec<String> = paths
            .iter()
            .map(|p| p.to_string_lossy().into_owned())
            .collect();
        let text = osteon::motion::file::to_json(&g, &names, 30.0);
        let s = load_bytes("g.json", text.as_bytes(), &LoadOptions::default()).unwrap();
        assert_eq!(s.clips.len(), 1);
        // A minute at 30 fps, served at the viewer's 60.
        assert!(
            (s.clips[0].clip.duration() - 60.0).abs() < 0.1,
            "{}",
            s.clips[0].clip.duration()
        );
        assert!(s.notes.iter().any(|n| n.contains("motion graph")));
        let e = load_bytes("x.json", b"{}", &LoadOptions::default())
            .err()
            .unwrap();
        assert!(e.contains("not a motion graph"), "{e}");
    }

    #[test]
    fn springs_taken_back_in_time_give_what_stepping_from_rest_gives() {
        // The walker's body: its belly is soft. Forward to the end, then back to
        // frames before, between and on checkpoints: each the state stepped from
        // frame 0, to the bit.
        let s = walker_scene();
        let frames = s.clips[0].clip.num_frames();
        let fresh = |f: usize| {
            *s.springs.lock().unwrap() = None;
            s.spring_offsets(0, f).unwrap()
        };
        let truth: Vec<Vec<Vec3>> = [0, 7, 40, 41, frames - 1].map(fresh).to_vec();
        assert!(
            truth[2].iter().any(|o| o.length() > 1e-4),
            "the springs do not move"
        );
        *s.springs.lock().unwrap() = None;
        s.spring_offsets(0, frames - 1).unwrap();
        for (f, want) in [frames - 1, 41, 40, 7, 0]
            .into_iter()
            .zip(truth.iter().rev())
        {
            let got = s.spring_offsets(0, f).unwrap();
            let apart = got
                .iter()
                .zip(want)
                .map(|(a, b)| (*a - *b).length())
                .fold(0.0, f32::max);
            assert!(apart == 0.0, "frame {f}: {apart} from stepping from rest");
        }
        let spacing = s.springs.lock().unwrap().as_ref().unwrap().spacing;
        assert!(
            spacing < 40,
            "spacing {spacing}: frame 41 is not after a checkpoint"
        );
    }

    #[test]
    fn bad_uploads_are_errors_with_file_line_column() {
        let e = load_bytes(
            "bad.bvh",
            b"HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 x\n",
            &LoadOptions::default(),
        )
        .err()
        .unwrap();
        assert!(e.starts_with("bad.bvh:4:"), "{e}");
        let e = load_bytes("x.png", b"\x89PNG", &LoadOptions::default())
            .err()
            .unwrap();
        assert!(e.contains("not a file the viewer reads"), "{e}");
        let e = load_bytes("x.glb", b"glTF\x02\0\0\0", &LoadOptions::default())
            .err()
            .unwrap();
        assert!(e.starts_with("x.glb: "), "{e}");
    }

    #[test]
    fn an_obj_without_skeleton_is_a_still_mesh() {
        let s = load_bytes(
            "tri.obj",
            b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            &LoadOptions::default(),
        )
        .unwrap();
        assert_eq!(s.skeleton.len(), 1);
        assert_eq!(s.clips.len(), 1);
        let (p, _) = s.skinned(0, 0, Method::Dqs).unwrap();
        assert!((p[1] - Vec3::X).length() < 1e-6);
    }
}
