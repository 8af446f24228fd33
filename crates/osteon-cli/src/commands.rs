//! One function per subcommand: read, call the core, print.

use crate::{Example, Format, IkLimits, IkMethod, Positions, ReadArgs, RigMethod, SkinMethod};
use osteon::glam::{Mat4, Vec3};
use osteon::io::bvh::{
    read_bvh_with, validate_bvh, with_bvh_channels, write_bvh, Bvh, ReadOptions,
};
use osteon::io::gltf::{
    read_gltf, write_gltf, write_gltf_document, Gltf, GltfOutput, Materials, MeshLook, Primitive,
};
use osteon::{forward_kinematics, Axis, Clip, Mesh, Pose, PositionMode, Wrap};
use std::io::Write;
use std::path::Path;

pub(crate) type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

/// A command line asking for what cannot be done (a flag's value, an output format, a
/// missing input): exit code 2, as clap's own usage errors, where a file that cannot
/// be read or written gives 1.
#[derive(Debug)]
pub(crate) struct Usage(pub String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// A usage error (exit code 2) saying `message`.
pub(crate) fn usage<T>(message: impl Into<String>) -> Result<T> {
    Err(Box::new(Usage(message.into())))
}

pub(crate) fn options(r: &ReadArgs) -> ReadOptions {
    let base = if r.lenient {
        ReadOptions::lenient()
    } else if r.strict {
        ReadOptions::strict()
    } else {
        ReadOptions::default()
    };
    ReadOptions {
        positions: match r.positions {
            Positions::Replace => PositionMode::Replace,
            Positions::Add => PositionMode::Add,
        },
        ..base
    }
}

fn has_ext(path: &Path, exts: &[&str]) -> bool {
    path.extension()
        .is_some_and(|e| exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

pub(crate) fn is_bvh(path: &Path) -> bool {
    has_ext(path, &["bvh"])
}

fn is_gltf(path: &Path) -> bool {
    has_ext(path, &["glb", "gltf"])
}

fn is_obj(path: &Path) -> bool {
    has_ext(path, &["obj"])
}

/// A glTF file with at least one skin.
fn read_character_file(path: &Path) -> Result<Gltf> {
    let g = read_gltf(path)?;
    if g.skins.is_empty() {
        return Err(format!("{}: no skin (skeleton) in this glTF file", path.display()).into());
    }
    Ok(g)
}

/// The clip `key` (name or index; default the first) of the first skin.
fn gltf_clip(path: &Path, g: &Gltf, key: Option<&str>) -> Result<(String, Clip)> {
    let skin = &g.skins[0];
    let a = match key {
        Some(k) => skin.animation(k),
        None => skin.animations.first(),
    };
    match a {
        Some(a) => Ok((a.name.clone(), a.clip.clone())),
        None => {
            let names: Vec<&str> = skin.animations.iter().map(|a| a.name.as_str()).collect();
            Err(format!(
                "{}: no animation {:?} (animations: {names:?})",
                path.display(),
                key.unwrap_or("")
            )
            .into())
        }
    }
}

pub(crate) fn read(path: &Path, r: &ReadArgs) -> Result<Bvh> {
    if !is_bvh(path) {
        return usage(format!("{}: expected a .bvh file", path.display()));
    }
    Ok(read_bvh_with(path, &options(r))?)
}

/// Writes a clip as BVH, or as a glTF skeleton with one animation named `name`.
fn write_clip(path: &Path, name: &str, clip: &Clip) -> Result<()> {
    if is_gltf(path) {
        return Ok(write_gltf(
            path,
            &GltfOutput::skeleton(clip.skeleton(), &[(name, clip)]),
        )?);
    }
    if !is_bvh(path) {
        return usage(format!(
            "{}: unsupported output format (expected .bvh, .glb or .gltf)",
            path.display()
        ));
    }
    Ok(write_bvh(
        path,
        &with_bvh_channels(clip, [Axis::Z, Axis::X, Axis::Y]),
    )?)
}

fn fmt_vec(v: Vec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

fn gltf_info(path: &Path) -> Result<u8> {
    let g = read_gltf(path)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", path.display())?;
    for (i, s) in g.skins.iter().enumerate() {
        writeln!(
            out,
            "skin {i} '{}': {} joints, roots {:?}",
            s.name,
            s.skeleton.len(),
            s.skeleton
                .roots()
                .map(|r| s.skeleton.name(r))
                .collect::<Vec<_>>()
        )?;
        for a in &s.animations {
            writeln!(
                out,
                "  animation '{}': {} frames at {:.3} fps, {:.3} s",
                a.name,
                a.clip.num_frames(),
                a.clip.fps(),
                a.clip.duration()
            )?;
        }
    }
    for (i, m) in g.meshes.iter().enumerate() {
        let (lo, hi) = m.mesh.bounds().unwrap_or_default();
        writeln!(
            out,
            "mesh {i} '{}': {} vertices, {} triangles, skin {}, {} influences, {} morph targets, bounds {} to {}",
            m.name,
            m.mesh.num_vertices(),
            m.mesh.num_triangles(),
            m.skin.map_or("none".into(), |s| s.to_string()),
            m.weights.as_ref().map_or(0, |w| w.max_influences()),
            m.morph_targets.len(),
            fmt_vec(lo),
            fmt_vec(hi)
        )?;
    }
    for w in &g.warnings {
        writeln!(out, "warning: {w}")?;
    }
    Ok(0)
}

/// "joints: 21 (+ 5 end sites)": how `info` and `example` count joints.
fn joint_count(sk: &osteon::Skeleton) -> String {
    let ends = (0..sk.len()).filter(|&j| sk.is_end_site(j)).count();
    format!("joints: {} (+ {ends} end sites)", sk.len() - ends)
}

fn obj_info(path: &Path) -> Result<u8> {
    let m = osteon::io::obj::read_obj(path)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", path.display())?;
    let (lo, hi) = m.bounds().unwrap_or_default();
    writeln!(
        out,
        "mesh: {} vertices, {} triangles, normals {}, texture coordinates {}, bounds {} to {} (size {})",
        m.num_vertices(),
        m.num_triangles(),
        if m.normals.len() == m.num_vertices() { "yes" } else { "no" },
        if m.uvs.len() == m.num_vertices() { "yes" } else { "no" },
        fmt_vec(lo),
        fmt_vec(hi),
        fmt_vec(hi - lo)
    )?;
    let e = m.edges();
    writeln!(
        out,
        "edges: {}",
        if e.is_closed_manifold() {
            format!("{}, a closed manifold surface", e.edges)
        } else {
            format!(
                "{}, {} on a boundary (holes), {} in more than two triangles, {} where the orientation flips",
                e.edges, e.boundary, e.non_manifold, e.inconsistent
            )
        }
    )?;
    Ok(0)
}

pub fn info(path: &Path, r: &ReadArgs) -> Result<u8> {
    if is_gltf(path) {
        return gltf_info(path);
    }
    if is_obj(path) {
        return obj_info(path);
    }
    if has_ext(path, &["pc2"]) {
        let c = osteon::io::pc2::read_pc2(path)?;
        let mut out = std::io::stdout().lock();
        writeln!(out, "{}", path.display())?;
        writeln!(
            out,
            "point cache: {} samples of {} points, from frame {} every {} frame(s)",
            c.samples(),
            c.points,
            c.start,
            c.rate
        )?;
        if let Some(&first) = c.positions.first() {
            let (lo, hi) = c
                .positions
                .iter()
                .fold((first, first), |(a, b), &p| (a.min(p), b.max(p)));
            writeln!(out, "bounds {} to {}", fmt_vec(lo), fmt_vec(hi))?;
        }
        return Ok(0);
    }
    if !is_bvh(path) {
        return usage(format!(
            "{}: info reads BVH, glTF (.glb, .gltf), OBJ and PC2 files",
            path.display()
        ));
    }
    let b = read(path, r)?;
    let clip = &b.clip;
    let sk = clip.skeleton();
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", path.display())?;
    writeln!(
        out,
        "{}, {} root(s), {} channels per frame",
        joint_count(sk),
        sk.roots().count(),
        sk.channel_count()
    )?;
    writeln!(
        out,
        "frames: {} at {:.4} fps (frame time {} s), duration {:.3} s",
        clip.num_frames(),
        clip.fps(),
        clip.frame_time(),
        clip.duration()
    )?;
    if b.declared_frames != clip.num_frames() {
        writeln!(out, "declared frames: {}", b.declared_frames)?;
    }
    match clip.bounds() {
        Some((lo, hi)) => writeln!(
            out,
            "motion bounds: min {} max {} size {}",
            fmt_vec(lo),
            fmt_vec(hi),
            fmt_vec(hi - lo)
        )?,
        None => writeln!(out, "motion bounds: none (no frames)")?,
    }
    writeln!(out, "joint tree:")?;
    for j in 0..sk.len() {
        let indent = "  ".repeat(sk.depth(j) + 1);
        let o = sk.offset(j);
        if sk.is_end_site(j) {
            writeln!(
                out,
                "{indent}{} (end site) offset {}",
                sk.name(j),
                fmt_vec(o)
            )?;
        } else {
            let c = sk.channels(j);
            writeln!(
                out,
                "{indent}{} offset {} channels {}: {c}",
                sk.name(j),
                fmt_vec(o),
                c.len()
            )?;
        }
    }
    if b.warnings.is_empty() {
        writeln!(out, "warnings: none")?;
    } else {
        writeln!(out, "warnings:")?;
        for w in &b.warnings {
            writeln!(out, "  {w}")?;
        }
    }
    Ok(0)
}

pub fn fk(
    path: &Path,
    clip_key: Option<&str>,
    frame: Option<usize>,
    time: Option<f64>,
    format: Format,
    r: &ReadArgs,
) -> Result<u8> {
    // A glTF clip's positions are the joints' global ones: the nodes above the
    // skeleton (the skin's root transform) apply.
    let (clip, above) = if is_gltf(path) {
        let g = read_character_file(path)?;
        let above = g.skins[0].root_transform;
        (gltf_clip(path, &g, clip_key)?.1, above)
    } else {
        if clip_key.is_some() {
            return usage("--clip names an animation of a glTF file; a BVH file has one clip");
        }
        (read(path, r)?.clip, Mat4::IDENTITY)
    };
    let sk = clip.skeleton();
    if clip.num_frames() == 0 {
        return Err(format!("{}: the clip has no frames", path.display()).into());
    }
    let mut model = vec![Mat4::IDENTITY; sk.len()];
    match time {
        Some(t) => {
            clip.check_time(t)?;
            let mut pose = Pose::identity(sk.len());
            clip.sample(t, Wrap::Clamp, &mut pose)?;
            forward_kinematics(sk, pose.as_ref(), &mut model)?;
        }
        None => {
            let f = frame.unwrap_or(0);
            if f >= clip.num_frames() {
                return Err(format!(
                    "frame {f} does not exist: the clip has {} frames (0 to {})",
                    clip.num_frames(),
                    clip.num_frames() - 1
                )
                .into());
            }
            forward_kinematics(sk, clip.frame(f), &mut model)?;
        }
    }
    let positions: Vec<[f32; 3]> = model
        .iter()
        .map(|m| (above * *m).w_axis.truncate().to_array())
        .collect();
    let mut out = std::io::stdout().lock();
    match format {
        Format::Json => {
            // Each f32 as its shortest decimal (not the longer text of its f64 value).
            let short = |v: f32| format!("{v}").parse::<f64>().unwrap_or(v as f64);
            let positions: Vec<[f64; 3]> = positions.iter().map(|p| p.map(short)).collect();
            let doc = serde_json::json!({ "joints": sk.names(), "positions": positions });
            writeln!(out, "{doc}")?;
        }
        Format::Csv => {
            writeln!(out, "joint,x,y,z")?;
            for (name, p) in sk.names().iter().zip(&positions) {
                let name = if name.contains([',', '"']) {
                    format!("\"{}\"", name.replace('"', "\"\""))
                } else {
                    name.clone()
                };
                writeln!(out, "{name},{},{},{}", p[0], p[1], p[2])?;
            }
        }
    }
    Ok(0)
}

#[derive(Clone, Copy)]
pub struct ConvertArgs<'a> {
    pub input: &'a Path,
    pub output: &'a Path,
    pub mesh: Option<&'a Path>,
    pub influences: usize,
    pub clip: Option<&'a str>,
    pub fps: Option<f64>,
    pub start: Option<f64>,
    pub end: Option<f64>,
    pub scale: Option<f32>,
}

/// A mesh as read, with what it is called and how it is drawn.
struct MeshFile {
    mesh: Mesh,
    name: String,
    /// From a glTF file: its primitives' materials, and the file's materials.
    primitives: Vec<Primitive>,
    materials: Materials,
}

impl MeshFile {
    fn look(&self) -> MeshLook<'_> {
        MeshLook {
            name: &self.name,
            primitives: &self.primitives,
            materials: &self.materials,
        }
    }
}

/// A mesh from OBJ (named by the file), or the first mesh of a glTF file (its name,
/// materials, textures and images kept).
fn read_mesh(path: &Path) -> Result<MeshFile> {
    if is_obj(path) {
        return Ok(MeshFile {
            mesh: osteon::io::obj::read_obj(path)?,
            name: path
                .file_stem()
                .map_or("mesh".into(), |s| s.to_string_lossy().into_owned()),
            primitives: Vec::new(),
            materials: Materials::default(),
        });
    }
    if is_gltf(path) {
        let g = read_gltf(path)?;
        let materials = g.materials;
        return match g.meshes.into_iter().next() {
            Some(m) => Ok(MeshFile {
                mesh: m.mesh,
                name: m.name,
                primitives: m.primitives,
                materials,
            }),
            None => Err(format!("{}: no mesh in this glTF file", path.display()).into()),
        };
    }
    usage(format!(
        "{}: expected a mesh (.obj, .glb or .gltf)",
        path.display()
    ))
}

fn check_scale(s: Option<f32>) -> Result<()> {
    match s {
        Some(s) if !(s.is_finite() && s != 0.0) => usage(format!(
            "--scale must be a finite non-zero number, found {s}"
        )),
        _ => Ok(()),
    }
}

/// glTF to glTF: the whole file kept (every mesh, skin, material and clip), its clips
/// edited, or only the clip `--clip` names.
fn convert_gltf_file(a: &ConvertArgs<'_>) -> Result<u8> {
    let Some(mut g) = read_gltf(a.input)?.retimed(a.clip, a.start, a.end, a.fps)? else {
        return Err(format!(
            "{}: no animation {:?}",
            a.input.display(),
            a.clip.unwrap_or("")
        )
        .into());
    };
    if let Some(s) = a.scale {
        g = g.scaled(s);
    }
    write_gltf_document(a.output, &g)?;
    let clips = g.skins.first().map_or(0, |s| s.animations.len());
    eprintln!(
        "wrote {}: {} meshes, {} skins, {clips} clips, {} materials",
        a.output.display(),
        g.meshes.len(),
        g.skins.len(),
        g.materials.materials.len()
    );
    Ok(0)
}

pub fn convert(a: &ConvertArgs<'_>, r: &ReadArgs) -> Result<u8> {
    check_scale(a.scale)?;
    if is_gltf(a.input) && is_gltf(a.output) && a.mesh.is_none() {
        return convert_gltf_file(a);
    }
    let (name, clip) = if is_gltf(a.input) {
        let g = read_character_file(a.input)?;
        gltf_clip(a.input, &g, a.clip)?
    } else {
        let name = a
            .input
            .file_stem()
            .map_or("clip".into(), |s| s.to_string_lossy().into_owned());
        (name, read(a.input, r)?.clip)
    };
    let mut clip = clip.retimed(a.start, a.end, a.fps)?;
    if let Some(s) = a.scale {
        clip = clip.scaled(s);
    }
    match a.mesh {
        Some(m) if is_gltf(a.output) => {
            let file = read_mesh(m)?;
            let mesh = &file.mesh;
            // As rig does: a mesh in other units than the skeleton is refused, not
            // skinned into nonsense.
            osteon::rig::check_overlap(mesh, &osteon::rig::rest_positions(clip.skeleton()))
                .map_err(|e| {
                    format!(
                        "{} and {}: {e}; use --scale (units), or osteon rig --fit",
                        m.display(),
                        a.input.display()
                    )
                })?;
            let weights = osteon::rig::distance_weights(mesh, clip.skeleton(), 4.0, a.influences)?;
            let clips = [(name.as_str(), &clip)];
            let out = GltfOutput {
                mesh: Some((mesh, &weights)),
                look: Some(file.look()),
                ..GltfOutput::skeleton(clip.skeleton(), &clips)
            };
            write_gltf(a.output, &out)?;
            eprintln!(
                "skinned {} ({} vertices) by distance to the bones",
                m.display(),
                mesh.num_vertices()
            );
        }
        Some(_) => return usage("--mesh needs a glTF output (.glb or .gltf)"),
        None => write_clip(a.output, &name, &clip)?,
    }
    eprintln!(
        "wrote {}: {} frames at {:.4} fps, {} joints",
        a.output.display(),
        clip.num_frames(),
        clip.fps(),
        clip.num_joints()
    );
    Ok(0)
}

/// Many conversions at once, on all cores: each input (files, folders, patterns) to
/// `dir/NAME.EXT` (a second NAME gets `_2`, in input order); every failure listed,
/// the others written; exit 1 when any failed.
pub fn convert_many(
    inputs: &[std::path::PathBuf],
    dir: &Path,
    ext: &str,
    each: &ConvertArgs<'_>,
    r: &ReadArgs,
) -> Result<u8> {
    if !["bvh", "glb", "gltf"].contains(&ext) {
        return usage(format!("--to {ext}: expected bvh, glb or gltf"));
    }
    let files = osteon::dataset::inputs::expand(inputs).or_else(usage)?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut taken = std::collections::HashSet::new();
    let outputs: Vec<std::path::PathBuf> = files
        .iter()
        .map(|f| {
            let stem = f
                .file_stem()
                .map_or("clip".into(), |s| s.to_string_lossy().into_owned());
            let mut name = format!("{stem}.{ext}");
            let mut k = 2;
            while !taken.insert(name.clone()) {
                name = format!("{stem}_{k}.{ext}");
                k += 1;
            }
            dir.join(name)
        })
        .collect();
    let errors = osteon::parallel::map_range(0..files.len(), files.len() > 1, |i| {
        let a = ConvertArgs {
            input: &files[i],
            output: &outputs[i],
            ..*each
        };
        convert(&a, r)
            .err()
            .map(|e| format!("{}: {e}", files[i].display()))
    });
    let failed: Vec<String> = errors.into_iter().flatten().collect();
    for e in &failed {
        eprintln!("{e}");
    }
    println!(
        "{}: {} of {} file(s) converted",
        dir.display(),
        files.len() - failed.len(),
        files.len()
    );
    Ok(if failed.is_empty() { 0 } else { 1 })
}

#[allow(clippy::too_many_arguments)]
pub fn skin(
    path: &Path,
    clip: Option<&str>,
    time: f64,
    frames: bool,
    method: SkinMethod,
    ffd: Option<&str>,
    wrinkles: Option<&str>,
    output: &Path,
) -> Result<u8> {
    let divisions = match ffd {
        None => None,
        Some(s) => {
            let d: Vec<usize> = s.split('x').filter_map(|x| x.trim().parse().ok()).collect();
            match d[..] {
                [l, m, n] if [l, m, n].iter().all(|&x| (1..=32).contains(&x)) => Some([l, m, n]),
                _ => {
                    return usage(format!(
                        "--ffd {s}: expected LxMxN, each 1 to 32 (e.g. 2x6x2)"
                    ))
                }
            }
        }
    };
    if !is_gltf(path) {
        return usage(format!(
            "{}: skin deforms a skinned glTF character (.glb or .gltf); rig a mesh to a skeleton first (osteon rig MESH SKELETON -o x.glb, or osteon rig --body SKELETON -o x.glb)",
            path.display()
        ));
    }
    if !frames && !is_obj(output) {
        return usage(format!(
            "{}: skin writes the deformed mesh as OBJ (-o x.obj); for a rigged glTF use osteon rig or convert --mesh",
            output.display()
        ));
    }
    let g = read_gltf(path)?;
    if g.meshes.is_empty() {
        return Err(format!("{}: no mesh in this glTF file", path.display()).into());
    }
    let method = osteon::skin::Method::from(method);
    let scene = osteon::deform::scene::Scene::new(&g)?;
    let Picked {
        name: anim,
        timing,
        duration,
    } = pick_animation(&scene, clip, path)?;
    let lattice = match divisions {
        Some(d) => {
            let Some((asset, sk)) = g.character() else {
                return Err(format!("{}: --ffd needs a skinned mesh", path.display()).into());
            };
            let rig = asset
                .rig(sk)
                .ok_or_else(|| format!("{}: the skinned mesh has no weights", path.display()))?;
            Some((
                osteon::deform::SkinnedLattice::around_rig(&rig, d)?,
                rig,
                sk,
            ))
        }
        None => None,
    };
    // The scene at time t: every mesh morphed then placed (skinned, under its joint,
    // or at its node); with --ffd the character through its skinned lattice.
    let wrinkles = match wrinkles {
        None => None,
        Some(spec) => Some(scene_wrinkles(&scene, spec, anim, timing, path)?),
    };
    let at = |t: f64| -> Result<osteon::Mesh> {
        let mut m = match &lattice {
            Some((l, rig, sk)) => {
                l.deform_rig(rig, osteon::deform::scene::pose_of(sk, anim, t).as_ref())?
            }
            None => scene.mesh_at(anim, t, method)?,
        };
        if let Some(w) = &wrinkles {
            w.apply(&mut m.positions, &m.normals)?;
            m.compute_normals();
        }
        Ok(m)
    };
    let Some(name) = anim else {
        osteon::io::obj::write_obj(output, &at(0.0)?)?;
        eprintln!("wrote {} (rest pose: no animation)", output.display());
        return Ok(0);
    };
    if frames {
        let Some(timing) = timing else {
            return usage(format!(
                "--frames: '{name}' animates no skin (no frames to step through); use --time"
            ));
        };
        let c = &timing.clip;
        std::fs::create_dir_all(output).map_err(|e| format!("{}: {e}", output.display()))?;
        for f in 0..c.num_frames() {
            let mesh = at(f as f64 * c.frame_time())?;
            osteon::io::obj::write_obj(output.join(format!("frame_{f:04}.obj")), &mesh)?;
        }
        eprintln!(
            "wrote {} frames of '{name}' to {}",
            c.num_frames(),
            output.display()
        );
        return Ok(0);
    }
    if !(0.0..=duration + 1e-9).contains(&time) {
        return Err(format!(
            "'{name}': time {time} s is outside the animation (0 to {duration} s)"
        )
        .into());
    }
    osteon::io::obj::write_obj(output, &at(time)?)?;
    eprintln!("wrote {}: '{name}' at {time} s", output.display());
    Ok(0)
}

/// `skin --wrinkles SPEC` (`auto`, or a JSON file) bound to the scene's rest mesh:
/// the character's skeleton places them, its clip gives the bends.
fn scene_wrinkles(
    scene: &osteon::deform::scene::Scene<'_>,
    spec: &str,
    anim: Option<&str>,
    timing: Option<&osteon::io::gltf::Animation>,
    path: &Path,
) -> Result<osteon::deform::Wrinkles> {
    let g = scene.gltf;
    let Some((_, skin)) = g.character() else {
        return Err(format!("{}: --wrinkles needs a skinned mesh", path.display()).into());
    };
    let text = if spec == "auto" {
        spec.to_string()
    } else {
        std::fs::read_to_string(spec).map_err(|e| format!("--wrinkles {spec}: {e}"))?
    };
    let rest = scene.mesh_at(None, 0.0, osteon::skin::Method::Lbs)?;
    let joints: Vec<osteon::glam::Vec3> = osteon::rig::rest_positions(&skin.skeleton)
        .iter()
        .map(|&p| skin.root_transform.transform_point3(p))
        .collect();
    let clip = timing.filter(|_| anim.is_some()).map(|a| &a.clip);
    let list = osteon::deform::wrinkles::from_spec(
        &text,
        &rest,
        &skin.skeleton,
        &joints,
        skin.root_transform,
        clip,
    )
    .map_err(|e| {
        format!(
            "{}: {e}",
            if spec == "auto" {
                path.display().to_string()
            } else {
                spec.to_string()
            }
        )
    })?;
    let w = osteon::deform::Wrinkles::new(&rest.positions, &list)?;
    eprintln!("{} wrinkle(s) placed", w.len());
    Ok(w)
}

/// An animation of a glTF scene as `--clip` names it (a name, an index, `none`; by
/// default the first): its name, the first skin's clip of that name (which times
/// it), and its duration (the longest of its clips and weights tracks).
struct Picked<'g> {
    name: Option<&'g str>,
    timing: Option<&'g osteon::io::gltf::Animation>,
    duration: f64,
}

fn pick_animation<'g>(
    scene: &osteon::deform::scene::Scene<'g>,
    clip: Option<&str>,
    path: &Path,
) -> Result<Picked<'g>> {
    let name = scene
        .pick(clip)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(Picked {
        name,
        timing: name.and_then(|n| scene.timing(n)),
        duration: name.map_or(0.0, |n| scene.duration(n)),
    })
}

/// A scene's animation as a mesh sequence: a PC2 point cache (start frame 0, sample
/// rate 1, sample k at time k / fps), a glTF morph animation, or a folder of OBJ files,
/// every mesh as `skin` writes them.
pub fn bake(
    path: &Path,
    clip: Option<&str>,
    fps: Option<f64>,
    method: SkinMethod,
    output: &Path,
) -> Result<u8> {
    use osteon::deform::sequence::{sample_count, write_sequence, SequenceFormat};
    if !is_gltf(path) {
        return usage(format!(
            "{}: bake reads a glTF scene (.glb or .gltf)",
            path.display()
        ));
    }
    if SequenceFormat::of(output).is_none() {
        return usage(format!(
            "{}: bake writes a PC2 point cache (-o x.pc2), a glTF morph animation (-o x.glb) or a folder of OBJ files (-o DIR)",
            output.display()
        ));
    }
    if let Some(f) = fps.filter(|f| !(f.is_finite() && *f > 0.0)) {
        return usage(format!("--fps {f}: expected a positive frame rate"));
    }
    let g = read_gltf(path)?;
    if g.meshes.is_empty() {
        return Err(format!("{}: no mesh in this glTF file", path.display()).into());
    }
    let scene = osteon::deform::scene::Scene::new(&g)?;
    let p = pick_animation(&scene, clip, path)?;
    let Some(name) = p.name else {
        return usage("bake needs an animation (--clip none has none)");
    };
    let fps = fps.unwrap_or_else(|| scene.fps(name));
    let samples = sample_count(p.duration, fps);
    let method = osteon::skin::Method::from(method);
    write_sequence(output, fps, samples, |k| {
        scene.mesh_at(Some(name), (k as f64 / fps).min(p.duration), method)
    })?;
    eprintln!(
        "wrote {}: '{name}', {samples} samples at {fps} fps ({:.3} s)",
        output.display(),
        p.duration
    );
    Ok(0)
}

pub struct FitRigArgs<'a> {
    pub sequence: &'a Path,
    pub bones: usize,
    pub rest: Option<&'a Path>,
    pub influences: usize,
    pub iterations: usize,
    pub clip: Option<&'a str>,
    pub fps: Option<f64>,
    pub png: Option<&'a Path>,
    pub output: &'a Path,
}

/// A skinned rig fitted to a mesh sequence, written as glTF: the rest mesh skinned to
/// bones at their centres, the sequence as the bones' clip.
pub fn fit_rig(a: &FitRigArgs<'_>) -> Result<u8> {
    use osteon::deform::sequence::read_sequence;
    if !is_gltf(a.output) {
        return usage(format!(
            "{}: fit-rig writes glTF (-o x.glb or x.gltf)",
            a.output.display()
        ));
    }
    if let Some(f) = a.fps.filter(|f| !(f.is_finite() && *f > 0.0)) {
        return usage(format!("--fps {f}: expected a positive frame rate"));
    }
    if let Some(p) = a.png.filter(|p| !has_ext(p, &["png"])) {
        return usage(format!("{}: --png writes a .png file", p.display()));
    }
    let start = std::time::Instant::now();
    let seq = read_sequence(a.sequence, a.clip, a.fps)?;
    let Some(rest) = seq.rest_mesh(a.sequence, a.rest)? else {
        return usage(format!(
            "{}: a PC2 file holds points only: give the mesh with --rest MESH.obj",
            a.sequence.display()
        ));
    };
    let options = osteon::deform::FitOptions {
        bones: a.bones,
        influences: a.influences,
        iterations: a.iterations,
        ..osteon::deform::FitOptions::new(a.bones)
    };
    let fit = osteon::deform::fit_rig(&rest.positions, &seq.frames.positions, &options)?;
    let fps = a.fps.or(seq.fps).unwrap_or(30.0);
    let (skeleton, clip, inverse_bind) = fit.skeleton_clip(fps)?;
    let mut mesh = rest;
    if mesh.normals.len() != mesh.positions.len() {
        mesh.compute_normals();
    }
    let clips = [("fit", &clip)];
    osteon::io::gltf::write_gltf(
        a.output,
        &osteon::io::gltf::GltfOutput {
            mesh: Some((&mesh, &fit.weights)),
            inverse_bind: Some(&inverse_bind),
            ..osteon::io::gltf::GltfOutput::skeleton(&skeleton, &clips)
        },
    )?;
    let diag = mesh.diagonal() as f64;
    if let Some(p) = a.png {
        let t = fit.frames() / 2;
        let bytes = osteon::builtin::fit_picture(&fit, &mesh.indices, seq.frames.sample(t), t);
        osteon::io::atomic::write_atomic(p, |w| w.write_all(&bytes))?;
        eprintln!(
            "wrote {}: the bones (left) and frame {t}'s error (right, red at 0.5 % of the diagonal)",
            p.display()
        );
    }
    println!(
        "{}: {} bones fitted to {} frames of {} points in {} rounds ({:.2} s): rms error {:.6} ({:.4} % of the {:.4} diagonal)",
        a.output.display(),
        a.bones,
        fit.frames(),
        seq.frames.points,
        fit.rms_history.len() - 1,
        start.elapsed().as_secs_f64(),
        fit.rms(),
        100.0 * fit.rms() / diag.max(f64::MIN_POSITIVE),
        diag
    );
    Ok(0)
}

/// Validates BVH, glTF and OBJ files: every problem (errors and warnings, with file,
/// line and column where the format has lines) on stderr, where problems go; on
/// stdout one `FILE: ok` per valid file and the count, which scripts read.
pub fn validate(files: &[std::path::PathBuf], r: &ReadArgs) -> Result<u8> {
    let opts = options(r);
    let mut invalid = 0;
    let mut out = std::io::stdout().lock();
    // Each file checked on a core, the reports printed in the files' order.
    let reports = osteon::parallel::map_range(0..files.len(), files.len() > 1, |i| {
        let path = &files[i];
        let (errors, warnings): (Vec<String>, Vec<String>) = match std::fs::read(path) {
            Err(e) => (vec![format!("{}: {e}", path.display())], Vec::new()),
            Ok(bytes) if is_bvh(path) => {
                let report = validate_bvh(&bytes, &opts);
                let warnings = report
                    .warnings
                    .iter()
                    .map(|w| match w.line {
                        Some(l) => format!("{}:{l}: warning: {}", path.display(), WarningText(w)),
                        None => format!("{}: warning: {w}", path.display()),
                    })
                    .collect();
                let errors = report
                    .errors
                    .into_iter()
                    .map(|e| format!("{}", e.in_file(path)))
                    .collect();
                (errors, warnings)
            }
            Ok(_) if is_gltf(path) => match read_gltf(path) {
                Ok(g) => (
                    Vec::new(),
                    g.warnings
                        .iter()
                        .map(|w| format!("{}: warning: {w}", path.display()))
                        .collect(),
                ),
                Err(e) => (vec![e.to_string()], Vec::new()),
            },
            Ok(_) if is_obj(path) => match osteon::io::obj::read_obj(path) {
                Ok(_) => (Vec::new(), Vec::new()),
                Err(e) => (vec![e.to_string()], Vec::new()),
            },
            Ok(_) => (
                vec![format!(
                    "{}: validate reads BVH, glTF (.glb, .gltf) and OBJ files",
                    path.display()
                )],
                Vec::new(),
            ),
        };
        (errors, warnings)
    });
    for (path, (errors, warnings)) in files.iter().zip(reports) {
        for p in warnings.iter().chain(&errors) {
            eprintln!("{p}");
        }
        if errors.is_empty() {
            writeln!(out, "{}: ok", path.display())?;
        } else {
            invalid += 1;
        }
    }
    writeln!(out, "{} file(s), {invalid} invalid", files.len())?;
    Ok(if invalid > 0 { 1 } else { 0 })
}

/// A warning without its "line N:" prefix, for `file:line:` output.
struct WarningText<'a>(&'a osteon::io::bvh::Warning);

impl std::fmt::Display for WarningText<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let w = osteon::io::bvh::Warning {
            line: None,
            kind: self.0.kind.clone(),
        };
        write!(f, "{w}")
    }
}

pub fn example(name: Example, output: &Path, png: Option<&Path>) -> Result<u8> {
    if png.is_some()
        && !matches!(
            name,
            Example::Twist
                | Example::Lattice
                | Example::Wrinkles
                | Example::Elbow
                | Example::Curl
                | Example::Jiggle
                | Example::Blendshapes
        )
    {
        return usage(
            "--png is a picture of the twist, lattice, wrinkles, elbow, curl, jiggle and blendshapes examples",
        );
    }
    if let Some(p) = png.filter(|p| !has_ext(p, &["png"])) {
        return usage(format!("{}: --png writes a .png file", p.display()));
    }
    let clip = match name {
        Example::Robot => osteon::builtin::robot(),
        Example::Walker => osteon::builtin::walker(),
        Example::Twist => return twist(output, png),
        Example::Blendshapes => {
            if !is_gltf(output) {
                return usage(format!(
                    "{}: the blendshapes example is glTF (.glb or .gltf)",
                    output.display()
                ));
            }
            osteon::io::gltf::write_gltf_document(output, &osteon::builtin::blend_shapes())?;
            eprintln!(
                "wrote {}: the skinned cylinder with targets bulge and taper, weights animated with its bend",
                output.display()
            );
            if let Some(p) = png {
                let bytes = osteon::builtin::blend_shapes_picture();
                osteon::io::atomic::write_atomic(p, |w| w.write_all(&bytes))?;
                eprintln!(
                    "wrote {}: bent by LBS, without (left) and with (right) the blend shapes",
                    p.display()
                );
            }
            return Ok(0);
        }
        Example::Lattice | Example::Wrinkles | Example::Elbow | Example::Curl | Example::Jiggle => {
            if !is_obj(output) {
                return usage(format!(
                    "{}: the {} example is OBJ (.obj)",
                    output.display(),
                    format!("{name:?}").to_lowercase()
                ));
            }
            let ((picture, mesh), what, sides) = match name {
                Example::Lattice => (
                    osteon::builtin::lattice_picture(),
                    "the cylinder bent 90 degrees through a 2x6x2 lattice",
                    "LBS (left) and the skinned lattice (right)",
                ),
                Example::Wrinkles => (
                    osteon::builtin::wrinkle_picture(),
                    "the cylinder bent 60 degrees with wrinkles inside the bend",
                    "LBS without (left) and with wrinkles (right)",
                ),
                Example::Jiggle => (
                    (osteon::builtin::jiggle_picture()?, osteon::builtin::jiggle_mesh()?),
                    "the cylinder's upper bone swung 90 degrees, its skin on springs, where it lags most",
                    "the top ring's lag over three seconds at 24 (blue), 60 (green) and 240 (red) frames a second",
                ),
                Example::Curl => (
                    osteon::builtin::curl_picture()?,
                    "the walker's body with muscles, its left arm curled 110 degrees",
                    "the arm by LBS without (left) and with muscles (right, red where the skin rose most)",
                ),
                _ => (
                    osteon::builtin::elbow_wrinkle_picture()?,
                    "the walker's body, its left elbow bent 75 degrees, with wrinkles inside",
                    "the elbow by LBS without (left) and with wrinkles (right)",
                ),
            };
            osteon::io::obj::write_obj(output, &mesh)?;
            eprintln!("wrote {}: {what}", output.display());
            if let Some(p) = png {
                osteon::io::atomic::write_atomic(p, |w| w.write_all(&picture))?;
                eprintln!("wrote {}: {sides}", p.display());
            }
            return Ok(0);
        }
    };
    write_clip(output, &format!("{name:?}").to_lowercase(), &clip)?;
    eprintln!(
        "wrote {}: {}, {} frames at {} fps",
        output.display(),
        joint_count(clip.skeleton()),
        clip.num_frames(),
        clip.fps()
    );
    Ok(0)
}

/// The skinned cylinder with its twist and bend clips, as glTF; and its picture.
fn twist(output: &Path, png: Option<&Path>) -> Result<u8> {
    if !is_gltf(output) {
        return usage(format!(
            "{}: the twist example is glTF (.glb or .gltf)",
            output.display()
        ));
    }
    let c = osteon::builtin::cylinder(33, 32);
    let clips = c.clips();
    let named: Vec<(&str, &Clip)> = clips.iter().map(|(n, c)| (n.as_str(), c)).collect();
    write_gltf(
        output,
        &GltfOutput {
            skeleton: &c.skeleton,
            mesh: Some((&c.mesh, &c.weights)),
            inverse_bind: None,
            clips: &named,
            root_transform: Mat4::IDENTITY,
            look: None,
        },
    )?;
    eprintln!(
        "wrote {}: a cylinder of {} vertices, clips twist and bend",
        output.display(),
        c.mesh.num_vertices()
    );
    if let Some(p) = png {
        let bytes = osteon::builtin::twist_picture(180.0);
        osteon::io::atomic::write_atomic(p, |w| w.write_all(&bytes))?;
        eprintln!(
            "wrote {}: LBS (left) and DQS (right), twisted 180 degrees",
            p.display()
        );
    }
    Ok(0)
}

pub fn body(
    path: &Path,
    resolution: usize,
    thickness: f32,
    output: &Path,
    r: &ReadArgs,
) -> Result<u8> {
    if !(thickness.is_finite() && thickness > 0.0) {
        return usage(format!(
            "--thickness must be a positive number, found {thickness}"
        ));
    }
    if !is_obj(output) {
        return usage(format!(
            "{}: body writes OBJ (-o x.obj); for a body skinned to the skeleton as glTF use osteon rig --body",
            output.display()
        ));
    }
    let skeleton = if is_gltf(path) {
        read_character_file(path)?.skins.swap_remove(0).skeleton
    } else {
        read(path, r)?.clip.skeleton().clone()
    };
    let t = std::time::Instant::now();
    let mesh = osteon::rig::body(
        &skeleton,
        &osteon::rig::BodyOptions {
            resolution,
            thickness,
        },
    )?;
    osteon::io::obj::write_obj(output, &mesh)?;
    eprintln!(
        "wrote {}: {} vertices, {} triangles, in {:.2} s",
        output.display(),
        mesh.num_vertices(),
        mesh.num_triangles(),
        t.elapsed().as_secs_f64()
    );
    Ok(0)
}

pub struct RigArgs<'a> {
    pub inputs: &'a [std::path::PathBuf],
    pub body: bool,
    /// The skeleton found in the mesh, with its up and front axes.
    pub auto_skeleton: Option<(&'a str, &'a str)>,
    pub method: RigMethod,
    pub influences: usize,
    pub clips: &'a [std::path::PathBuf],
    pub scale: Option<f32>,
    pub fit: bool,
    pub output: &'a Path,
}

/// The skeleton with its bind pose and clips, from BVH (the rest pose; the file's
/// motion as a clip) or glTF (the inverse bind matrices; every clip).
/// A rig's skeleton side: the joints, their inverse bind matrices (glTF) or none (the
/// rest pose is the bind pose), the transform above the skeleton, and the clips.
type SkeletonSide = (
    osteon::Skeleton,
    Option<Vec<Mat4>>,
    Mat4,
    Vec<(String, Clip)>,
);

fn skeleton_and_clips(path: &Path, r: &ReadArgs) -> Result<SkeletonSide> {
    if is_gltf(path) {
        let mut g = read_character_file(path)?;
        let s = g.skins.swap_remove(0);
        let clips = s.animations.into_iter().map(|a| (a.name, a.clip)).collect();
        return Ok((s.skeleton, Some(s.inverse_bind), s.root_transform, clips));
    }
    let clip = read(path, r)?.clip;
    let name = path
        .file_stem()
        .map_or("clip".into(), |s| s.to_string_lossy().into_owned());
    Ok((
        clip.skeleton().clone(),
        None,
        Mat4::IDENTITY,
        vec![(name, clip)],
    ))
}

pub fn rig(a: &RigArgs<'_>, r: &ReadArgs) -> Result<u8> {
    if !is_gltf(a.output) {
        return usage(format!(
            "{}: rig writes glTF (.glb or .gltf)",
            a.output.display()
        ));
    }
    if let Some((up, front)) = a.auto_skeleton {
        return rig_auto(a, r, up, front);
    }
    let (mesh_path, skel_path) = match (a.body, a.inputs) {
        (true, [s]) => (None, s.as_path()),
        (false, [m, s]) => (Some(m.as_path()), s.as_path()),
        (true, _) => return usage("with --body, give only the skeleton"),
        (false, _) => return usage("give the mesh and the skeleton (or --body and the skeleton)"),
    };
    let (skeleton, inverse_bind, root_transform, mut clips) = skeleton_and_clips(skel_path, r)?;
    for c in a.clips {
        let clip = read(c, r)?.clip;
        if !clip.skeleton().same_hierarchy(&skeleton) {
            return Err(format!(
                "{}: its joints are not those of {}",
                c.display(),
                skel_path.display()
            )
            .into());
        }
        clips.push((
            c.file_stem()
                .map_or("clip".into(), |s| s.to_string_lossy().into_owned()),
            clip,
        ));
    }
    let file = mesh_path.map(read_mesh).transpose()?;
    let side = RigSide {
        skeleton,
        inverse_bind,
        root_transform,
        clips,
        skel_path,
        mesh_path,
    };
    rig_mesh(a, file, side)
}

/// What [`rig_mesh`] binds: the skeleton side and where it came from.
struct RigSide<'p> {
    skeleton: osteon::Skeleton,
    inverse_bind: Option<Vec<Mat4>>,
    root_transform: Mat4,
    clips: Vec<(String, Clip)>,
    skel_path: &'p Path,
    mesh_path: Option<&'p Path>,
}

/// `rig MESH --auto-skeleton [--clip C...]`: the skeleton found in the mesh, the
/// clips retargeted onto it.
fn rig_auto(a: &RigArgs<'_>, r: &ReadArgs, up: &str, front: &str) -> Result<u8> {
    let [mesh_path] = a.inputs else {
        return usage("with --auto-skeleton, give only the mesh");
    };
    let (up, front) = axes_args(up, front)?;
    let file = read_mesh(mesh_path)?;
    let found = find_skeleton(
        mesh_path,
        &file.mesh,
        osteon::skeletonize::Want::Auto,
        up,
        front,
    )?;
    let mut clips = Vec::new();
    for c in a.clips {
        let clip = read(c, r)?.clip;
        let done = osteon::retarget::retarget(&clip, &found.skeleton)
            .map_err(|e| format!("{}: {e}", c.display()))?;
        let matched = done.source_of.iter().filter(|s| s.is_some()).count();
        let joints = (0..found.skeleton.len())
            .filter(|&j| !found.skeleton.is_end_site(j))
            .count();
        eprintln!(
            "retarget {}: {matched} of {joints} joints matched by name or role",
            c.display()
        );
        clips.push((
            c.file_stem()
                .map_or("clip".into(), |s| s.to_string_lossy().into_owned()),
            done.clip,
        ));
    }
    let side = RigSide {
        skeleton: found.skeleton,
        inverse_bind: None,
        root_transform: Mat4::IDENTITY,
        clips,
        skel_path: mesh_path,
        mesh_path: Some(mesh_path),
    };
    rig_mesh(a, Some(file), side)
}

/// `--up` and `--front`, which must be perpendicular.
fn axes_args(up: &str, front: &str) -> Result<(Vec3, Vec3)> {
    let (up, front) = (axis_arg("--up", up)?, axis_arg("--front", front)?);
    if up.dot(front) != 0.0 {
        return usage("--up and --front must be perpendicular axes");
    }
    Ok((up, front))
}

/// An axis given as `x`, `-y`, …
fn axis_arg(flag: &str, s: &str) -> Result<Vec3> {
    let (sign, name) = match s.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, s.strip_prefix('+').unwrap_or(s)),
    };
    let v = match name.to_ascii_lowercase().as_str() {
        "x" => Vec3::X,
        "y" => Vec3::Y,
        "z" => Vec3::Z,
        _ => return usage(format!("{flag} {s:?}: expected x, y, z, -x, -y or -z")),
    };
    Ok(v * sign)
}

/// The skeleton of `mesh` (read from `path`), with what was done on stderr.
fn find_skeleton(
    path: &Path,
    mesh: &Mesh,
    want: osteon::skeletonize::Want,
    up: Vec3,
    front: Vec3,
) -> Result<osteon::skeletonize::Found> {
    let found = osteon::skeletonize::skeleton_of(mesh, &Default::default(), want, up, front)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let rep = &found.report;
    if let Some(why) = &rep.remeshed {
        eprintln!(
            "remeshed: {why}; contracted a closed surface of {} vertices made from voxels",
            rep.contracted_vertices
        );
    }
    eprintln!(
        "curve skeleton: {} vertices contracted in {} rounds (area to {:.2} %), {} nodes, {} pieces, {} cycles broken, {} twig nodes pruned, {:.2} s",
        rep.contracted_vertices,
        rep.rounds,
        100.0 * rep.area_ratio,
        rep.nodes,
        rep.pieces,
        rep.cycles_broken,
        rep.pruned,
        rep.seconds
    );
    match &found.humanoid {
        Ok(h) => eprintln!(
            "humanoid: {:?}, confidence {:.2}, height {:.4}",
            h.rest_pose, h.confidence, h.height
        ),
        Err(e) if want == osteon::skeletonize::Want::Auto => {
            eprintln!(
                "{e}: keeping the curve skeleton ({} joints)",
                found.skeleton.len()
            )
        }
        Err(_) => {}
    }
    Ok(found)
}

/// `osteon skeleton MESH -o SKEL.bvh [--curve CURVE.obj]`.
pub fn skeleton(
    mesh_path: &Path,
    output: &Path,
    curve: Option<&Path>,
    (up, front): (&str, &str),
    plain: bool,
    png: Option<&Path>,
) -> Result<u8> {
    if !is_bvh(output) {
        return usage(format!(
            "{}: skeleton writes BVH (-o x.bvh)",
            output.display()
        ));
    }
    if let Some(c) = curve.filter(|c| !is_obj(c)) {
        return usage(format!("{}: --curve writes OBJ lines (.obj)", c.display()));
    }
    if let Some(p) = png.filter(|p| !has_ext(p, &["png"])) {
        return usage(format!("{}: --png writes a .png file", p.display()));
    }
    let (up, front) = axes_args(up, front)?;
    // A glTF file's meshes all together, at rest in world space (as `osteon skin`
    // writes the rest pose): a character made of parts (RobotExpressive's rigid pieces
    // and skinned hands) is one figure.
    let mesh = if is_gltf(mesh_path) {
        let g = read_gltf(mesh_path)?;
        osteon::deform::scene::scene_mesh(&g, None, 0.0, osteon::skin::Method::Lbs)
            .map_err(|e| format!("{}: {e}", mesh_path.display()))?
    } else {
        read_mesh(mesh_path)?.mesh
    };
    let want = if plain {
        osteon::skeletonize::Want::Curve
    } else {
        osteon::skeletonize::Want::Auto
    };
    let found = find_skeleton(mesh_path, &mesh, want, up, front)?;
    write_bvh(output, &osteon::skeletonize::rest_clip(&found.skeleton))?;
    eprintln!(
        "wrote {}: {} joints",
        output.display(),
        found.skeleton.len()
    );
    if let Some(c) = curve {
        let (points, segments) = found.tree.segments();
        osteon::io::obj::write_polylines_obj(c, &points, &segments)?;
        eprintln!("wrote {}: {} segments", c.display(), segments.len());
    }
    if let Some(p) = png {
        let picture =
            osteon::builtin::skeleton_picture(&mesh, &found.tree, &found.joints, up, front);
        osteon::io::atomic::write_atomic(p, |w| w.write_all(&picture))?;
        eprintln!("wrote {}", p.display());
    }
    Ok(0)
}

/// Weights for `file`'s mesh (`None`: a body made around the skeleton, after
/// `--scale`) bound to the skeleton side, written as glTF.
fn rig_mesh(a: &RigArgs<'_>, file: Option<MeshFile>, side: RigSide<'_>) -> Result<u8> {
    let RigSide {
        mut skeleton,
        mut inverse_bind,
        root_transform,
        mut clips,
        skel_path,
        mesh_path,
    } = side;
    if let Some(s) = a.scale {
        if !(s.is_finite() && s > 0.0) {
            return usage(format!("--scale must be a positive number, found {s}"));
        }
        skeleton = skeleton.scaled(s);
        clips = clips.into_iter().map(|(n, c)| (n, c.scaled(s))).collect();
        inverse_bind = None;
    }
    let bind = |sk: &osteon::Skeleton, ib: &Option<Vec<Mat4>>| match ib {
        Some(m) => osteon::rig::bind_positions(m),
        None => osteon::rig::rest_positions(sk),
    };
    let file = match file {
        Some(f) => f,
        None => {
            let t = std::time::Instant::now();
            let m = osteon::rig::body(&skeleton, &Default::default())?;
            eprintln!(
                "body: {} vertices in {:.2} s",
                m.num_vertices(),
                t.elapsed().as_secs_f64()
            );
            MeshFile {
                mesh: m,
                name: "body".into(),
                primitives: Vec::new(),
                materials: Materials::default(),
            }
        }
    };
    let mesh = &file.mesh;
    if a.fit {
        let (s, d) = osteon::rig::fit(mesh, &bind(&skeleton, &inverse_bind));
        skeleton = osteon::rig::fitted_skeleton(&skeleton, s, d);
        clips = clips
            .into_iter()
            .map(|(n, c)| (n, osteon::rig::fitted_clip(&c, s, d)))
            .collect();
        inverse_bind = None;
        eprintln!(
            "fit: skeleton scaled by {s:.4} and moved by {:.3?}",
            d.to_array()
        );
    }
    let joints = bind(&skeleton, &inverse_bind);
    osteon::rig::check_overlap(mesh, &joints).map_err(|m| {
        format!(
            "{} and {}: {m}; use --scale (units) or --fit",
            mesh_path.map_or(skel_path, |p| p).display(),
            skel_path.display()
        )
    })?;
    let t = std::time::Instant::now();
    let weights = match a.method {
        RigMethod::Distance => {
            osteon::rig::distance_weights_at(mesh, &skeleton, &joints, 4.0, a.influences)?
        }
        RigMethod::Heat => {
            let opts = osteon::rig::HeatOptions {
                influences: a.influences,
                ..Default::default()
            };
            // A bar on stderr once the solve has run for a second (and stderr is a terminal).
            let bar = indicatif::ProgressBar::with_draw_target(
                Some(1000),
                indicatif::ProgressDrawTarget::stderr(),
            );
            bar.set_style(
                indicatif::ProgressStyle::with_template("{msg:14} [{bar:40}] {percent:>3}%")
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            let started = std::time::Instant::now();
            let mut on_progress = |phase: osteon::rig::HeatPhase, f: f32| {
                if started.elapsed().as_secs_f32() > 1.0 {
                    bar.set_message(format!("{phase:?}").to_lowercase());
                    let base = match phase {
                        osteon::rig::HeatPhase::Laplacian => 0.0,
                        osteon::rig::HeatPhase::Visibility => 0.1,
                        osteon::rig::HeatPhase::Factorisation => 0.6,
                        osteon::rig::HeatPhase::Solves => 0.85,
                    };
                    let width = if phase == osteon::rig::HeatPhase::Visibility {
                        0.5
                    } else {
                        0.0
                    };
                    bar.set_position((1000.0 * (base + width * f)) as u64);
                }
            };
            let (w, rep) = osteon::rig::heat_weights_with_progress(
                mesh,
                &skeleton,
                &joints,
                &opts,
                &mut on_progress,
            )?;
            bar.finish_and_clear();
            let tm = rep.timings;
            eprintln!(
                "heat: {} vertices welded, {} degenerate triangles, {} pieces ({} seeing no bone, weighted by distance), {} vertices seeing no bone; Laplacian {:.2} s, visibility {:.2} s, factorisation {:.2} s, solves {:.2} s",
                rep.welded_vertices,
                rep.degenerate_triangles,
                rep.pieces,
                rep.blind_pieces.len(),
                rep.blind_vertices,
                tm.laplacian,
                tm.visibility,
                tm.factorisation,
                tm.solves
            );
            w
        }
    };
    eprintln!("weights: {:.2} s", t.elapsed().as_secs_f64());
    let named: Vec<(&str, &Clip)> = clips.iter().map(|(n, c)| (n.as_str(), c)).collect();
    let out = GltfOutput {
        skeleton: &skeleton,
        mesh: Some((mesh, &weights)),
        inverse_bind: inverse_bind.as_deref(),
        clips: &named,
        root_transform,
        look: Some(file.look()),
    };
    write_gltf(a.output, &out)?;
    eprintln!(
        "wrote {}: {} vertices, {} joints, {} clips",
        a.output.display(),
        mesh.num_vertices(),
        skeleton.len(),
        named.len()
    );
    Ok(0)
}

pub struct IkArgs<'a> {
    pub input: &'a Path,
    pub targets: &'a [String],
    pub frame: usize,
    pub all_frames: bool,
    pub method: IkMethod,
    pub roots: &'a [String],
    pub orientations: &'a [String],
    pub translate_root: bool,
    pub limits: IkLimits,
    pub output: &'a Path,
}

/// `JOINT=...`: the joint (by name) and the rest.
fn joint_and<'s>(sk: &osteon::Skeleton, s: &'s str, flag: &str) -> Result<(usize, &'s str)> {
    let Some((name, rest)) = s.split_once('=') else {
        return usage(format!("{flag} {s:?}: expected JOINT=..."));
    };
    match sk.find(name) {
        Some(j) => Ok((j, rest)),
        None => usage(format!(
            "{flag} {s:?}: the skeleton has no joint named {name:?}"
        )),
    }
}

/// `X,Y,...`: finite numbers separated by commas; `None` when any piece is not one.
fn floats(s: &str) -> Option<Vec<f32>> {
    s.split(',')
        .map(|x| x.trim().parse::<f32>().ok().filter(|v| v.is_finite()))
        .collect()
}

pub fn ik(a: &IkArgs<'_>, r: &ReadArgs) -> Result<u8> {
    use osteon::ik::{solve_frames, Limits, Method, SolveOptions, Target};
    let clip = read(a.input, r)?.clip;
    let sk = clip.skeleton();
    if !is_bvh(a.output) {
        return usage(format!("{}: ik writes BVH (-o x.bvh)", a.output.display()));
    }
    let mut targets = Vec::new();
    for t in a.targets {
        let (tip, xyz) = joint_and(sk, t, "--target")?;
        let v = floats(xyz).unwrap_or_default();
        if v.len() != 3 {
            return usage(format!("--target {t:?}: expected JOINT=X,Y,Z"));
        }
        targets.push(Target::at(tip, Vec3::new(v[0], v[1], v[2])));
    }
    for o in a.orientations {
        let (tip, xyzw) = joint_and(sk, o, "--orientation")?;
        let v = floats(xyzw).unwrap_or_default();
        let q = match v[..] {
            [x, y, z, w] => osteon::glam::Quat::from_xyzw(x, y, z, w),
            _ => return usage(format!("--orientation {o:?}: expected JOINT=X,Y,Z,W")),
        };
        if !q.is_finite() || (q.length() - 1.0).abs() > 1e-3 {
            return usage(format!(
                "--orientation {o:?}: expected a unit quaternion X,Y,Z,W, found length {}",
                q.length()
            ));
        }
        match targets.iter_mut().find(|t| t.tip == tip) {
            Some(t) => t.orientation = Some(q.normalize()),
            None => return usage(format!("--orientation {o:?}: that joint has no --target")),
        }
    }
    for s in a.roots {
        let (tip, root) = joint_and(sk, s, "--root")?;
        let Some(root) = sk.find(root) else {
            return usage(format!("--root {s:?}: no joint named {root:?}"));
        };
        match targets.iter_mut().find(|t| t.tip == tip) {
            Some(t) => t.root = Some(root),
            None => return usage(format!("--root {s:?}: that joint has no --target")),
        }
    }
    // A BVH file moves only its root: a solve that may translate starts there (the
    // body pulled along by its hands).
    if a.translate_root {
        for t in targets.iter_mut() {
            let mut top = t.tip;
            while let Some(p) = sk.parent(top) {
                top = p;
            }
            match t.root {
                None => t.root = Some(top),
                Some(r) if r != top => {
                    return usage(format!(
                        "--translate-root moves the skeleton's root {:?} (a BVH file moves no \
                         other joint): --root {} must name it or be left out",
                        sk.name(top),
                        sk.name(t.tip)
                    ))
                }
                Some(_) => {}
            }
        }
    }
    if !a.all_frames && a.frame >= clip.num_frames() {
        return Err(format!(
            "frame {} does not exist: the clip has {} frames",
            a.frame,
            clip.num_frames()
        )
        .into());
    }
    let method = match a.method {
        IkMethod::Fabrik => Method::Fabrik,
        IkMethod::Ccd => Method::Ccd,
        IkMethod::Dls => Method::Dls,
        IkMethod::TwoBone => Method::TwoBone,
    };
    let limits = match a.limits {
        IkLimits::Dof => Some(Limits::from_skeleton(sk)),
        IkLimits::Clip => Some(Limits::from_clip(&clip)),
        IkLimits::None => None,
    };
    let frames = if a.all_frames {
        0..clip.num_frames()
    } else {
        a.frame..a.frame + 1
    };
    let options = SolveOptions {
        method,
        tolerance: 1e-4 * osteon::rig::rest_size(sk),
        iterations: 100,
        translate_root: a.translate_root,
    };
    let (out, sols) = solve_frames(&clip, frames, &targets, &options, limits.as_ref())?;
    write_bvh(a.output, &out)?;
    for (k, t) in targets.iter().enumerate() {
        let errs: Vec<f32> = sols
            .iter()
            .skip(k)
            .step_by(targets.len())
            .map(|s| s.error)
            .collect();
        let worst = errs.iter().copied().fold(0.0f32, f32::max);
        let reached = sols
            .iter()
            .skip(k)
            .step_by(targets.len())
            .filter(|s| s.converged)
            .count();
        eprintln!(
            "{}: {reached} of {} frames on target, farthest {worst:.4} (file units)",
            sk.name(t.tip),
            errs.len()
        );
    }
    eprintln!("wrote {}", a.output.display());
    Ok(0)
}

pub fn footlock(input: &Path, joints: &[String], output: &Path, r: &ReadArgs) -> Result<u8> {
    let clip = read(input, r)?.clip;
    let sk = clip.skeleton();
    if !is_bvh(output) {
        return usage(format!(
            "{}: footlock writes BVH (-o x.bvh)",
            output.display()
        ));
    }
    let mut feet = Vec::new();
    for name in joints {
        match sk.find(name) {
            Some(j) => feet.push(j),
            None => {
                return usage(format!(
                    "--joints: the skeleton has no joint named {name:?}"
                ))
            }
        }
    }
    let feet = if feet.is_empty() {
        osteon::ik::footlock::find_feet(sk)
    } else {
        feet
    };
    if feet.is_empty() {
        return Err(format!(
            "{}: no feet found: name them with --joints",
            input.display()
        )
        .into());
    }
    let (out, contacts) = osteon::ik::footlock::footlock(&clip, Some(&feet), &Default::default())?;
    write_bvh(output, &out)?;
    let mut err = std::io::stderr().lock();
    for c in &contacts {
        writeln!(
            err,
            "{} frames {}-{}: sliding {:.4} -> {:.4}",
            sk.name(c.foot),
            c.start,
            c.end,
            c.sliding_before,
            c.sliding_after
        )?;
    }
    let before: f32 = contacts.iter().map(|c| c.sliding_before).sum();
    let after: f32 = contacts.iter().map(|c| c.sliding_after).sum();
    writeln!(
        err,
        "feet {}: {} contacts, sliding {before:.4} -> {after:.4} (file units); wrote {}",
        feet.iter()
            .map(|&f| sk.name(f))
            .collect::<Vec<_>>()
            .join(", "),
        contacts.len(),
        output.display()
    )?;
    Ok(0)
}

/// `osteon muscles`: humanoid muscles placed on a character, written as JSON.
pub fn muscles(path: &Path, front: &str, output: &Path, r: &ReadArgs) -> Result<u8> {
    let front = axis_arg("--front", front)?;
    if !has_ext(output, &["json"]) {
        return usage(format!(
            "{}: muscles writes JSON (-o muscles.json)",
            output.display()
        ));
    }
    let (skeleton, mesh, weights, joints) = if is_gltf(path) {
        let g = read_character_file(path)?;
        let asset = g
            .meshes
            .iter()
            .find(|m| m.weights.is_some() && m.skin.is_some())
            .ok_or_else(|| format!("{}: no skinned mesh to place muscles in", path.display()))?;
        let skin = &g.skins[asset.skin.expect("a skin")];
        let joints = osteon::rig::bind_positions(&skin.inverse_bind);
        (
            skin.skeleton.clone(),
            asset.mesh.clone(),
            asset.weights.clone().expect("weights"),
            joints,
        )
    } else {
        let skeleton = read(path, r)?.clip.skeleton().clone();
        let (mesh, weights, _) =
            osteon::rig::rigged_body(&skeleton, &Default::default(), &Default::default())?;
        let joints = osteon::rig::rest_positions(&skeleton);
        (skeleton, mesh, weights, joints)
    };
    let placed = osteon::deform::humanoid_muscles(&skeleton, &joints, &mesh, &weights, front)?;
    if placed.is_empty() {
        return Err(format!(
            "{}: no humanoid limbs found by joint name (LeftArm, LeftForeArm, LeftUpLeg ... in any common naming)",
            path.display()
        )
        .into());
    }
    let bound = osteon::deform::Muscles::new(placed, &mesh.positions, skeleton.len())?;
    let text = serde_json::to_string_pretty(&bound.to_json(&skeleton)).expect("JSON");
    osteon::io::atomic::write_atomic(output, |w| w.write_all(text.as_bytes()))?;
    eprintln!(
        "wrote {}: {} muscles ({}); {} (vertex, muscle) pairs of skin they lift",
        output.display(),
        bound.muscles.len(),
        bound
            .muscles
            .iter()
            .map(|m| m.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        bound.bound()
    );
    Ok(0)
}
