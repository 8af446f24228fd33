//! One function per subcommand: read, call the core, print.

use crate::{Example, Format, Positions, ReadArgs};
use osteon::glam::{Mat4, Vec3};
use osteon::io::bvh::{read_bvh_with, validate_bvh, write_bvh, Bvh, ReadOptions};
use osteon::{forward_kinematics, Clip, Pose, PositionMode, Wrap};
use std::io::Write;
use std::path::Path;

type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;

fn options(r: &ReadArgs) -> ReadOptions {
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

fn is_bvh(path: &Path) -> bool {
    path.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
}

fn read(path: &Path, r: &ReadArgs) -> Result<Bvh> {
    if !is_bvh(path) {
        return Err(format!("{}: expected a .bvh file", path.display()).into());
    }
    Ok(read_bvh_with(path, &options(r))?)
}

fn write_clip(path: &Path, clip: &Clip) -> Result<()> {
    if !is_bvh(path) {
        return Err(format!(
            "{}: unsupported output format (this version writes .bvh)",
            path.display()
        )
        .into());
    }
    Ok(write_bvh(path, clip)?)
}

fn fmt_vec(v: Vec3) -> String {
    format!("({:.3}, {:.3}, {:.3})", v.x, v.y, v.z)
}

pub fn info(path: &Path, r: &ReadArgs) -> Result<u8> {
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

pub fn convert(
    input: &Path,
    output: &Path,
    fps: Option<f64>,
    start: Option<f64>,
    end: Option<f64>,
    scale: Option<f32>,
    r: &ReadArgs,
) -> Result<u8> {
    let mut clip = read(input, r)?.clip;
    if start.is_some() || end.is_some() {
        clip = clip.trim(start.unwrap_or(0.0), end.unwrap_or(clip.duration()))?;
    }
    if let Some(f) = fps {
        clip = clip.resample(f)?;
    }
    if let Some(s) = scale {
        if !(s.is_finite() && s != 0.0) {
            return Err(format!("--scale must be a finite non-zero number, found {s}").into());
        }
        clip = clip.scaled(s);
    }
    write_clip(output, &clip)?;
    eprintln!(
        "wrote {}: {} frames at {:.4} fps, {} joints",
        output.display(),
        clip.num_frames(),
        clip.fps(),
        clip.num_joints()
    );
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
    };
    write_clip(output, &clip)?;
    eprintln!(
        "wrote {}: {} joints, {} frames at {} fps",
        output.display(),
        clip.num_joints(),
        clip.num_frames(),
        clip.fps()
    );
    Ok(0)
}
