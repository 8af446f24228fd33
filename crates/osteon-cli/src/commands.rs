//! One function per subcommand: read, call the core, print.

use crate::{Example, Format, Positions, ReadArgs, RigMethod, SkinMethod};
use osteon::glam::{Mat4, Vec3};
use osteon::io::bvh::{
    read_bvh_with, validate_bvh, with_bvh_channels, write_bvh, Bvh, ReadOptions,
};
use osteon::io::gltf::{read_gltf, write_gltf, Gltf, GltfOutput};
use osteon::{forward_kinematics, Axis, Clip, Mesh, Pose, PositionMode, Wrap};
use std::io::Write;
use std::path::Path;

pub(crate) type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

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

fn is_bvh(path: &Path) -> bool {
    has_ext(path, &["bvh"])
}

fn is_gltf(path: &Path) -> bool {
    has_ext(path, &["glb", "gltf"])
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

fn read(path: &Path, r: &ReadArgs) -> Result<Bvh> {
    if !is_bvh(path) {
        return Err(format!("{}: expected a .bvh file", path.display()).into());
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
        return Err(format!(
            "{}: unsupported output format (expected .bvh, .glb or .gltf)",
            path.display()
        )
        .into());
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
            m.weights.as_ref().map_or(0, |w| w.k()),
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

pub fn info(path: &Path, r: &ReadArgs) -> Result<u8> {
    if is_gltf(path) {
        return gltf_info(path);
    }
    let b = read(path, r)?;
    let clip = &b.clip;
    let sk = clip.skeleton();
    let ends = (0..sk.len()).filter(|&j| sk.is_end_site(j)).count();
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", path.display())?;
    writeln!(
        out,
        "joints: {} (+ {ends} end sites), {} root(s), {} channels per frame",
        sk.len() - ends,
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
    frame: Option<usize>,
    time: Option<f64>,
    format: Format,
    r: &ReadArgs,
) -> Result<u8> {
    let b = read(path, r)?;
    let clip = &b.clip;
    let sk = clip.skeleton();
    if clip.num_frames() == 0 {
        return Err(format!("{}: the clip has no frames", path.display()).into());
    }
    let mut model = vec![Mat4::IDENTITY; sk.len()];
    match time {
        Some(t) => {
            if !(0.0..=clip.duration() + 1e-9).contains(&t) {
                return Err(format!(
                    "time {t} s is outside the clip (0 to {} s)",
                    clip.duration()
                )
                .into());
            }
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
        .map(|m| m.w_axis.truncate().to_array())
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

/// A mesh from OBJ, or the first mesh of a glTF file.
fn read_mesh(path: &Path) -> Result<Mesh> {
    if has_ext(path, &["obj"]) {
        return Ok(osteon::io::obj::read_obj(path)?);
    }
    if is_gltf(path) {
        let g = read_gltf(path)?;
        return match g.meshes.into_iter().next() {
            Some(m) => Ok(m.mesh),
            None => Err(format!("{}: no mesh in this glTF file", path.display()).into()),
        };
    }
    Err(format!("{}: expected a mesh (.obj, .glb or .gltf)", path.display()).into())
}

pub fn convert(a: &ConvertArgs<'_>, r: &ReadArgs) -> Result<u8> {
    let (name, mut clip) = if is_gltf(a.input) {
        let g = read_character_file(a.input)?;
        gltf_clip(a.input, &g, a.clip)?
    } else {
        let name = a
            .input
            .file_stem()
            .map_or("clip".into(), |s| s.to_string_lossy().into_owned());
        (name, read(a.input, r)?.clip)
    };
    if a.start.is_some() || a.end.is_some() {
        clip = clip.trim(a.start.unwrap_or(0.0), a.end.unwrap_or(clip.duration()))?;
    }
    if let Some(f) = a.fps {
        clip = clip.resample(f)?;
    }
    if let Some(s) = a.scale {
        if !(s.is_finite() && s != 0.0) {
            return Err(format!("--scale must be a finite non-zero number, found {s}").into());
        }
        clip = clip.scaled(s);
    }
    match a.mesh {
        Some(m) if is_gltf(a.output) => {
            let mesh = read_mesh(m)?;
            let weights = osteon::rig::distance_weights(&mesh, clip.skeleton(), 4.0, a.influences)?;
            let clips = [(name.as_str(), &clip)];
            let out = GltfOutput {
                mesh: Some((&mesh, &weights)),
                ..GltfOutput::skeleton(clip.skeleton(), &clips)
            };
            write_gltf(a.output, &out)?;
            eprintln!(
                "skinned {} ({} vertices) by distance to the bones",
                m.display(),
                mesh.num_vertices()
            );
        }
        Some(_) => return Err("--mesh needs a glTF output (.glb or .gltf)".into()),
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

pub fn skin(
    path: &Path,
    clip: Option<&str>,
    time: f64,
    frames: bool,
    method: SkinMethod,
    output: &Path,
) -> Result<u8> {
    let g = read_character_file(path)?;
    let Some((asset, skin)) = g.character() else {
        return Err(format!("{}: no skinned mesh in this glTF file", path.display()).into());
    };
    let rig = asset
        .rig(skin)
        .ok_or_else(|| format!("{}: the skinned mesh has no weights", path.display()))?;
    let method = match method {
        SkinMethod::Lbs => osteon::skin::Method::Lbs,
        SkinMethod::Dqs => osteon::skin::Method::Dqs,
    };
    let anim = match clip {
        Some(k) => Some(
            skin.animation(k)
                .ok_or_else(|| format!("{}: no animation {k:?}", path.display()))?,
        ),
        None => skin.animations.first(),
    };
    let Some(anim) = anim else {
        // No animation: the bind pose.
        let pose = Pose::rest(&skin.skeleton);
        osteon::io::obj::write_obj(output, &rig.deform(pose.as_ref(), method)?)?;
        eprintln!(
            "wrote {} (bind pose: the file has no animation)",
            output.display()
        );
        return Ok(0);
    };
    let c = &anim.clip;
    if frames {
        std::fs::create_dir_all(output).map_err(|e| format!("{}: {e}", output.display()))?;
        for f in 0..c.num_frames() {
            let mesh = rig.deform(c.frame(f), method)?;
            osteon::io::obj::write_obj(output.join(format!("frame_{f:04}.obj")), &mesh)?;
        }
        eprintln!(
            "wrote {} frames of '{}' to {}",
            c.num_frames(),
            anim.name,
            output.display()
        );
        return Ok(0);
    }
    if !(0.0..=c.duration() + 1e-9).contains(&time) {
        return Err(format!(
            "time {time} s is outside '{}' (0 to {} s)",
            anim.name,
            c.duration()
        )
        .into());
    }
    let mut pose = Pose::identity(skin.skeleton.len());
    c.sample(time, Wrap::Clamp, &mut pose)?;
    osteon::io::obj::write_obj(output, &rig.deform(pose.as_ref(), method)?)?;
    eprintln!("wrote {}: '{}' at {time} s", output.display(), anim.name);
    Ok(0)
}

pub fn validate(files: &[std::path::PathBuf], r: &ReadArgs) -> Result<u8> {
    let opts = options(r);
    let mut invalid = 0;
    for path in files {
        let errors: Vec<String> = match std::fs::read(path) {
            Err(e) => vec![format!("{}: {e}", path.display())],
            Ok(_) if !is_bvh(path) => vec![format!("{}: expected a .bvh file", path.display())],
            Ok(bytes) => {
                let report = validate_bvh(&bytes, &opts);
                for w in &report.warnings {
                    match w.line {
                        Some(l) => println!("{}:{l}: warning: {}", path.display(), WarningText(w)),
                        None => println!("{}: warning: {w}", path.display()),
                    }
                }
                report
                    .errors
                    .into_iter()
                    .map(|e| format!("{}", e.in_file(path)))
                    .collect()
            }
        };
        for e in &errors {
            println!("{e}");
        }
        if errors.is_empty() {
            println!("{}: ok", path.display());
        } else {
            invalid += 1;
        }
    }
    println!("{} file(s), {invalid} invalid", files.len());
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

pub fn example(name: Example, output: &Path) -> Result<u8> {
    let clip = match name {
        Example::Robot => osteon::builtin::robot(),
        Example::Walker => osteon::builtin::walker(),
        Example::Twist => return twist(output),
    };
    write_clip(output, &format!("{name:?}").to_lowercase(), &clip)?;
    eprintln!(
        "wrote {}: {} joints, {} frames at {} fps",
        output.display(),
        clip.num_joints(),
        clip.num_frames(),
        clip.fps()
    );
    Ok(0)
}

/// The skinned cylinder with its twist and bend clips, as glTF.
fn twist(output: &Path) -> Result<u8> {
    if !is_gltf(output) {
        return Err(format!(
            "{}: the twist example is glTF (.glb or .gltf)",
            output.display()
        )
        .into());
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
        },
    )?;
    eprintln!(
        "wrote {}: a cylinder of {} vertices, clips twist and bend",
        output.display(),
        c.mesh.num_vertices()
    );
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
        return Err(format!("--thickness must be a positive number, found {thickness}").into());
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
        return Err(format!("{}: rig writes glTF (.glb or .gltf)", a.output.display()).into());
    }
    let (mesh_path, skel_path) = match (a.body, a.inputs) {
        (true, [s]) => (None, s.as_path()),
        (false, [m, s]) => (Some(m.as_path()), s.as_path()),
        (true, _) => return Err("with --body, give only the skeleton".into()),
        (false, _) => {
            return Err("give the mesh and the skeleton (or --body and the skeleton)".into())
        }
    };
    let (mut skeleton, mut inverse_bind, root_transform, mut clips) =
        skeleton_and_clips(skel_path, r)?;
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
    if let Some(s) = a.scale {
        if !(s.is_finite() && s > 0.0) {
            return Err(format!("--scale must be a positive number, found {s}").into());
        }
        skeleton = skeleton.scaled(s);
        clips = clips.into_iter().map(|(n, c)| (n, c.scaled(s))).collect();
        inverse_bind = None;
    }
    let bind = |sk: &osteon::Skeleton, ib: &Option<Vec<Mat4>>| match ib {
        Some(m) => osteon::rig::bind_positions(m),
        None => osteon::rig::rest_positions(sk),
    };
    let t = std::time::Instant::now();
    let mesh = match mesh_path {
        Some(m) => read_mesh(m)?,
        None => {
            let m = osteon::rig::body(&skeleton, &Default::default())?;
            eprintln!(
                "body: {} vertices in {:.2} s",
                m.num_vertices(),
                t.elapsed().as_secs_f64()
            );
            m
        }
    };
    if a.fit {
        let (s, d) = osteon::rig::fit(&mesh, &bind(&skeleton, &inverse_bind));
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
    osteon::rig::check_overlap(&mesh, &joints).map_err(|m| {
        format!(
            "{} and {}: {m}",
            mesh_path.map_or(skel_path, |p| p).display(),
            skel_path.display()
        )
    })?;
    let t = std::time::Instant::now();
    let weights = match a.method {
        RigMethod::Distance => {
            osteon::rig::distance_weights_at(&mesh, &skeleton, &joints, 4.0, a.influences)?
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
                &mesh,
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
        mesh: Some((&mesh, &weights)),
        inverse_bind: inverse_bind.as_deref(),
        clips: &named,
        root_transform,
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
