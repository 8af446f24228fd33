//! The dataset builder against independent computations: naive f64 forward kinematics,
//! rotations rebuilt from each representation, finite differences, naive statistics,
//! and a corpus of real files, variants and broken files read back from the store.
#![cfg(feature = "dataset")]

mod common;

use osteon::dataset::manifest::{self, Status};
use osteon::dataset::zarr::ArrayMeta;
use osteon::dataset::{self, ClipArrays, Feature, Options, Scale};
use osteon::glam::{DQuat, DVec3, Quat};
use osteon::io::bvh::{parse_bvh, read_bvh, write_bvh, ReadOptions};
use osteon::Clip;
use std::path::{Path, PathBuf};

fn real(name: &str) -> Option<Clip> {
    let dir = common::shared_data()?;
    Some(read_bvh(dir.join("bvh").join(name)).unwrap().clip)
}

fn floats(b: &[u8]) -> Vec<f32> {
    bytemuck::pod_collect_to_vec(b)
}

/// Model positions by the textbook recursion, in f64.
fn naive_positions(clip: &Clip) -> Vec<DVec3> {
    let sk = clip.skeleton();
    let j = sk.len();
    let mut out = Vec::new();
    for f in 0..clip.num_frames() {
        let mut rot = vec![DQuat::IDENTITY; j];
        let mut pos = vec![DVec3::ZERO; j];
        for k in 0..j {
            let q = clip.rotations()[f * j + k].as_dquat();
            let t = clip.translations()[f * j + k].as_dvec3();
            match sk.parent(k) {
                Some(p) => {
                    rot[k] = (rot[p] * q).normalize();
                    pos[k] = pos[p] + rot[p] * t;
                }
                None => {
                    rot[k] = q.normalize();
                    pos[k] = t;
                }
            }
        }
        out.extend(pos);
    }
    out
}

#[test]
fn arrays_of_real_clips_against_independent_computations() {
    for name in ["games105_walk_forward.bvh", "cmu_01_03.bvh"] {
        let Some(clip) = real(name) else { return };
        let a = ClipArrays::compute(&clip, &Feature::ALL);
        let (n, j) = (clip.num_frames(), clip.num_joints());
        assert_eq!((a.frames, a.joints), (n, j));
        let size = osteon::rig::rest_size(clip.skeleton()) as f64;
        // World positions against naive f64 forward kinematics.
        let naive = naive_positions(&clip);
        let world = floats(a.bytes(Feature::PositionsWorld).unwrap());
        let mut worst = 0f64;
        for (i, p) in naive.iter().enumerate() {
            let w = DVec3::new(
                world[i * 3] as f64,
                world[i * 3 + 1] as f64,
                world[i * 3 + 2] as f64,
            );
            worst = worst.max((w - *p).length());
        }
        assert!(
            worst < 2e-5 * size.max(100.0),
            "{name}: positions off by {worst}"
        );
        // Quaternions: the clip's rotations up to sign, hemisphere-continuous.
        let q = floats(a.bytes(Feature::Quaternions).unwrap());
        let quat = |i: usize| {
            DQuat::from_xyzw(
                q[i * 4] as f64,
                q[i * 4 + 1] as f64,
                q[i * 4 + 2] as f64,
                q[i * 4 + 3] as f64,
            )
        };
        for i in 0..n * j {
            let src = clip.rotations()[i].as_dquat();
            assert!(
                quat(i).dot(src).abs() > 1.0 - 1e-6,
                "{name}: quaternion {i}"
            );
            if i >= j {
                assert!(quat(i).dot(quat(i - j)) >= 0.0, "{name}: sign flip at {i}");
            } else {
                assert!(quat(i).w >= 0.0);
            }
        }
        // 6D back to a rotation (Gram-Schmidt), matrices and axis-angle: each the
        // quaternion's rotation within 1e-6.
        let r6 = floats(a.bytes(Feature::Rot6d).unwrap());
        let m9 = floats(a.bytes(Feature::Matrices).unwrap());
        let aa = floats(a.bytes(Feature::AxisAngle).unwrap());
        let mut worst = 0f64;
        for i in 0..n * j {
            let c0 = DVec3::new(r6[i * 6] as f64, r6[i * 6 + 1] as f64, r6[i * 6 + 2] as f64);
            let c1 = DVec3::new(
                r6[i * 6 + 3] as f64,
                r6[i * 6 + 4] as f64,
                r6[i * 6 + 5] as f64,
            );
            let x = c0.normalize();
            let y = (c1 - x * x.dot(c1)).normalize();
            let z = x.cross(y);
            let qi = quat(i).normalize();
            let rows = &m9[i * 9..i * 9 + 9];
            let v = DVec3::new(aa[i * 3] as f64, aa[i * 3 + 1] as f64, aa[i * 3 + 2] as f64);
            let from_aa = if v.length() < 1e-12 {
                DQuat::IDENTITY
            } else {
                DQuat::from_axis_angle(v.normalize(), v.length())
            };
            assert!(v.length() <= std::f64::consts::PI + 1e-6);
            for (k, axis) in [DVec3::X, DVec3::Y, DVec3::Z].into_iter().enumerate() {
                let want = qi * axis;
                let gs = [x, y, z][k];
                // Column k of R from the rows of `matrices`.
                let col = DVec3::new(rows[k] as f64, rows[3 + k] as f64, rows[6 + k] as f64);
                worst = worst
                    .max((gs - want).length())
                    .max((col - want).length())
                    .max((from_aa * axis - want).length());
            }
        }
        assert!(worst < 1e-6, "{name}: rotations rebuilt off by {worst}");
        // Velocities: central differences of the naive positions.
        let vel = floats(a.bytes(Feature::Velocities).unwrap());
        let dt = clip.frame_time();
        let mut worst = 0f64;
        for f in 1..n - 1 {
            for k in 0..j {
                let d = (naive[(f + 1) * j + k] - naive[(f - 1) * j + k]) / (2.0 * dt);
                let i = (f * j + k) * 3;
                let v = DVec3::new(vel[i] as f64, vel[i + 1] as f64, vel[i + 2] as f64);
                worst = worst.max((v - d).length());
            }
        }
        assert!(
            worst < 4e-5 * size.max(100.0) / dt,
            "{name}: velocities off by {worst}"
        );
        // Local positions: the world ones turned by the heading about the root on the
        // floor; the root's own local x, z are 0.
        let local = floats(a.bytes(Feature::PositionsLocal).unwrap());
        let root = floats(a.bytes(Feature::Root).unwrap());
        let r = clip.skeleton().roots().next().unwrap();
        let mut worst = 0f64;
        for f in 0..n {
            let (x, z, c, s) = (
                root[f * 4] as f64,
                root[f * 4 + 1] as f64,
                root[f * 4 + 2] as f64,
                root[f * 4 + 3] as f64,
            );
            assert!((c * c + s * s - 1.0).abs() < 1e-5);
            let wr = naive[f * j + r];
            worst = worst.max((wr.x - x).abs()).max((wr.z - z).abs());
            let turn = DQuat::from_rotation_y(s.atan2(c));
            for k in 0..j {
                let i = (f * j + k) * 3;
                let l = DVec3::new(local[i] as f64, local[i + 1] as f64, local[i + 2] as f64);
                let back = turn * l + DVec3::new(x, 0.0, z);
                worst = worst.max((back - naive[f * j + k]).length());
            }
            assert!(local[(f * j + r) * 3].abs() < 1e-3 && local[(f * j + r) * 3 + 2].abs() < 1e-3);
        }
        assert!(
            worst < 4e-5 * size.max(100.0),
            "{name}: local positions off by {worst}"
        );
        // The heading is where the character goes: the root's floor displacement over
        // the walk points along the mean facing.
        if !name.contains("walk") {
            continue;
        }
        let mean_facing = (0..n).fold(DVec3::ZERO, |acc, f| {
            acc + DVec3::new(root[f * 4 + 3] as f64, 0.0, root[f * 4 + 2] as f64)
        });
        let go = naive[(n - 1) * j + r] - naive[r];
        let go = DVec3::new(go.x, 0.0, go.z);
        assert!(
            go.normalize().dot(mean_facing.normalize()) > 0.9,
            "{name}: heading {mean_facing:?} against displacement {go:?}"
        );
    }
}

#[test]
fn contacts_of_real_walk_and_run_by_hand() {
    let (Some(walk), Some(run)) = (
        real("games105_walk_forward.bvh"),
        real("games105_run_forward.bvh"),
    ) else {
        return;
    };
    let c = |clip: &Clip| {
        ClipArrays::compute(clip, &[Feature::Contacts])
            .bytes(Feature::Contacts)
            .unwrap()
            .to_vec()
    };
    let (w, r) = (c(&walk), c(&run));
    let frames =
        |v: &[u8], side: usize| v.iter().skip(side).step_by(2).filter(|&&x| x == 1).count();
    // Walking: each foot is down more than a third of the time, and (double support, no
    // flight) some foot is down in nearly every frame.
    for side in 0..2 {
        assert!(
            frames(&w, side) * 3 > walk.num_frames(),
            "walk, foot {side}"
        );
    }
    let airborne = |v: &[u8]| v.chunks(2).filter(|p| p == &[0, 0]).count();
    assert!(
        airborne(&w) * 10 < walk.num_frames(),
        "walk airborne {}",
        airborne(&w)
    );
    // Running has flight phases: frames with neither foot down, more than walking.
    assert!(airborne(&r) * walk.num_frames() > airborne(&w) * run.num_frames());
    // A contact's foot is low: every contact frame's foot is within a tenth of the
    // rest height of its lowest point (a hand check of the detector's meaning).
    let body = osteon::motion::features::Body::find(walk.skeleton()).unwrap();
    let j = walk.num_joints();
    let mut p = vec![osteon::glam::Vec3::ZERO; walk.num_frames() * j];
    walk.world_positions(0..walk.num_frames(), &mut p).unwrap();
    let h = osteon::ik::footlock::contact_height(walk.skeleton());
    for (side, &foot) in body.feet.iter().enumerate() {
        let low = (0..walk.num_frames())
            .map(|f| p[f * j + foot].y)
            .fold(f32::INFINITY, f32::min);
        for f in 0..walk.num_frames() {
            if w[f * 2 + side] == 1 {
                assert!(p[f * j + foot].y - low < 0.1 * h, "frame {f} foot {side}");
            }
        }
    }
}

/// A corpus in a temporary folder: real files, copies, resampled, scaled and renamed
/// variants, and broken files.
fn corpus(dir: &Path) -> Option<Vec<PathBuf>> {
    let data = common::shared_data()?;
    let mut files = Vec::new();
    for name in [
        "games105_walk_forward.bvh",
        "games105_run_forward.bvh",
        "games105_idle.bvh",
    ] {
        let to = dir.join(name);
        std::fs::copy(data.join("bvh").join(name), &to).unwrap();
        files.push(to);
    }
    let walk = read_bvh(&files[0]).unwrap().clip;
    // Same content, another name: stored once.
    let copy = dir.join("copy_of_walk.bvh");
    std::fs::copy(&files[0], &copy).unwrap();
    files.push(copy);
    // Resampled: the same skeleton, another rate.
    let slow = dir.join("walk_30fps.bvh");
    write_bvh(&slow, &walk.resample(30.0).unwrap()).unwrap();
    files.push(slow);
    // Scaled to centimetres: another skeleton (offsets differ).
    let cm = dir.join("walk_cm.bvh");
    write_bvh(&cm, &walk.scaled(100.0)).unwrap();
    files.push(cm);
    // Truncated in the middle of its frames, a broken hierarchy, a text file.
    let text = std::fs::read_to_string(&files[1]).unwrap();
    let cut = dir.join("cut.bvh");
    std::fs::write(&cut, &text[..text.len() * 2 / 3]).unwrap();
    files.push(cut);
    let bad = dir.join("bad.bvh");
    std::fs::write(&bad, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 zero\n").unwrap();
    files.push(bad);
    let notes = dir.join("notes.txt");
    std::fs::write(&notes, "not motion").unwrap();
    files.push(notes);
    files.push(data.join("mesh").join("Fox.glb"));
    Some(files)
}

fn read_array(out: &Path, group: &str, name: &str) -> (ArrayMeta, Vec<u8>) {
    let m = ArrayMeta::read(&out.join("groups").join(group).join(name)).unwrap();
    let b = m.read_all().unwrap();
    (m, b)
}

#[test]
fn a_corpus_with_variants_and_broken_files_to_a_store() {
    let dir = common::scratch("dataset-corpus");
    let Some(files) = corpus(&dir) else { return };
    let out = dir.join("out.zarr");
    let o = Options {
        chunk_frames: 64, // many chunks, clips across their edges
        window: Some((32, 16)),
        ..Options::default()
    };
    let s = dataset::build(&files, &out, &o, &|_| {}).unwrap();
    assert_eq!((s.files, s.failed, s.skipped), (10, 3, 1));
    let rows = manifest::read(&out.join("manifest.parquet")).unwrap();
    let row = |f: &str| rows.iter().find(|r| r.file.ends_with(f)).unwrap();
    // Failures with where they are.
    let cut = row("cut.bvh");
    assert_eq!(cut.status, Status::Failed);
    assert!(cut.line.unwrap() > 100, "{cut:?}");
    let bad = row("bad.bvh");
    assert_eq!((bad.line, bad.column), (Some(4), Some(14)), "{bad:?}");
    assert!(row("notes.txt")
        .error
        .as_deref()
        .unwrap()
        .contains("expected .bvh"));
    // The copy names the clip holding its content.
    let copy = row("copy_of_walk.bvh");
    let walk = row("games105_walk_forward.bvh");
    assert_eq!(copy.status, Status::Skipped);
    assert_eq!((&copy.group, copy.clip), (&walk.group, walk.clip));
    assert!(copy
        .error
        .as_deref()
        .unwrap()
        .contains("games105_walk_forward.bvh"));
    // Groups: the 25-joint games105 rig (walk, idle, 30 fps walk), the run (captured
    // with other offsets), the walk's rig in centimetres, the fox.
    let root = osteon::dataset::zarr::read_attrs(&out).unwrap();
    let groups: Vec<String> = root["groups"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g.as_str().unwrap().to_string())
        .collect();
    assert_eq!(groups.len(), 4, "{groups:?}");
    let g = walk.group.clone().unwrap();
    assert_ne!(row("walk_cm.bvh").group.as_ref(), Some(&g));
    assert_eq!(row("walk_30fps.bvh").group.as_ref(), Some(&g));
    assert!((row("walk_30fps.bvh").fps.unwrap() - 30.0).abs() < 1e-9);
    // Every stored clip's arrays read back from the chunks as computed from its file.
    let attrs = osteon::dataset::zarr::read_attrs(&out.join("groups").join(&g)).unwrap();
    let stored_files: Vec<&str> = attrs["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap())
        .collect();
    assert_eq!(stored_files.len(), 3);
    let (_, off) = read_array(&out, &g, "offsets");
    let off: Vec<i64> = bytemuck::pod_collect_to_vec(&off);
    for (c, f) in stored_files.iter().enumerate() {
        let clip = read_bvh(f).unwrap().clip;
        let want = ClipArrays::compute(&clip, &o.features);
        assert_eq!((off[c + 1] - off[c]) as usize, clip.num_frames());
        for &feat in &o.features {
            let (m, all) = read_array(&out, &g, feat.name());
            let row = m.row_bytes();
            let got = &all[off[c] as usize * row..off[c + 1] as usize * row];
            assert_eq!(got, want.bytes(feat).unwrap(), "{f} {}", feat.name());
        }
    }
    // Windows: inside one clip each, every start the stride allows.
    let (_, w) = read_array(&out, &g, "windows");
    let w: Vec<i64> = bytemuck::pod_collect_to_vec(&w);
    let expected: usize = (0..3)
        .map(|c| {
            let n = (off[c + 1] - off[c]) as usize;
            if n >= 32 {
                (n - 32) / 16 + 1
            } else {
                0
            }
        })
        .sum();
    assert_eq!(w.len(), expected);
    for &s in &w {
        let c = off.partition_point(|&o| o <= s) - 1;
        assert!(s + 32 <= off[c + 1], "window {s} leaves clip {c}");
    }
    // Statistics: a naive f64 pass over the stored rows.
    for feat in [Feature::PositionsWorld, Feature::Contacts] {
        let (m, all) = read_array(&out, &g, feat.name());
        let vals: Vec<f64> = match feat {
            Feature::Contacts => all.iter().map(|&b| b as f64).collect(),
            _ => floats(&all).iter().map(|&x| x as f64).collect(),
        };
        let width = m.row_shape.iter().product::<usize>();
        let (_, mean) = read_array(&out, &g, &format!("stats/{}/mean", feat.name()));
        let (_, std) = read_array(&out, &g, &format!("stats/{}/std", feat.name()));
        let (mean, std): (Vec<f64>, Vec<f64>) = (
            bytemuck::pod_collect_to_vec(&mean),
            bytemuck::pod_collect_to_vec(&std),
        );
        let rows = vals.len() / width;
        for k in 0..width {
            let col: Vec<f64> = (0..rows).map(|r| vals[r * width + k]).collect();
            let mu = col.iter().sum::<f64>() / rows as f64;
            let sd = (col.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / rows as f64).sqrt();
            assert!(
                (mean[k] - mu).abs() < 1e-9 * (1.0 + mu.abs()),
                "{} mean {k}",
                feat.name()
            );
            assert!(
                (std[k] - sd).abs() < 1e-9 * (1.0 + sd),
                "{} std {k}",
                feat.name()
            );
        }
    }
    // The same inputs again: every file known or failed again, the store unchanged.
    let before = tree(&out);
    let again = dataset::build(&files, &out, &o, &|_| {}).unwrap();
    assert_eq!(
        (again.known, again.clips, again.failed),
        (7, 0, 3),
        "{again:?}"
    );
    let after = tree(&out);
    for (k, v) in &before {
        if !k.contains("stats") {
            assert!(after.get(k) == Some(v), "{k} changed");
        }
    }
}

/// Every file under `dir` with its bytes.
fn tree(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_string_lossy().into_owned(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

#[test]
fn resumed_build_equals_one_build() {
    let dir = common::scratch("dataset-resume");
    let Some(files) = corpus(&dir) else { return };
    let o = Options {
        chunk_frames: 50,
        window: Some((20, 7)),
        ..Options::default()
    };
    let whole = dir.join("whole.zarr");
    dataset::build(&files, &whole, &o, &|_| {}).unwrap();
    let parts = dir.join("parts.zarr");
    dataset::build(&files[..2], &parts, &o, &|_| {}).unwrap();
    dataset::build(&files, &parts, &o, &|_| {}).unwrap();
    let (a, b) = (tree(&whole), tree(&parts));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        let chunk = Path::new(k)
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with(|c: char| c.is_ascii_digit());
        if k.contains("stats/") && chunk {
            // Merged through the stored (n, mean, std): equal to rounding.
            let m = ArrayMeta::read(&whole.join(Path::new(k).parent().unwrap())).unwrap();
            let x: Vec<f64> = bytemuck::pod_collect_to_vec(&m.read_all().unwrap());
            let m2 = ArrayMeta {
                path: parts.join(Path::new(k).parent().unwrap()),
                ..m
            };
            let y: Vec<f64> = bytemuck::pod_collect_to_vec(&m2.read_all().unwrap());
            for (p, q) in x.iter().zip(&y) {
                assert!((p - q).abs() <= 1e-9 * (1.0 + p.abs()), "{k}: {p} vs {q}");
            }
        } else if k != "manifest.parquet" {
            assert!(b[k] == *v, "{k} differs");
        }
    }
    let (ra, rb) = (
        manifest::read(&whole.join("manifest.parquet")).unwrap(),
        manifest::read(&parts.join("manifest.parquet")).unwrap(),
    );
    let key = |r: &manifest::Row| (r.file.clone(), r.status, r.group.clone(), r.clip);
    let mut ka: Vec<_> = ra.iter().map(key).collect();
    let mut kb: Vec<_> = rb.iter().map(key).collect();
    ka.sort();
    kb.sort();
    assert_eq!(ka, kb);
}

#[test]
fn units_resampling_and_refusals() {
    // --units auto: the CMU conversion's unit, metres for games105, centimetres for a
    // copy scaled by 100.
    let (Some(cmu), Some(walk)) = (real("cmu_01_03.bvh"), real("games105_walk_forward.bvh")) else {
        return;
    };
    let h = |c: &Clip| {
        let p = osteon::rig::rest_positions(c.skeleton());
        let ys: Vec<f32> = p.iter().map(|v| v.y).collect();
        (ys.iter().cloned().fold(f32::MIN, f32::max) - ys.iter().cloned().fold(f32::MAX, f32::min))
            as f64
    };
    assert_eq!(dataset::file::auto_units(h(&cmu)).0, "cmu");
    assert_eq!(dataset::file::auto_units(h(&walk)).0, "m");
    assert_eq!(dataset::file::auto_units(h(&walk.scaled(100.0))).0, "cm");
    // A frame time of 0.0333333 is the file's: 30.00003 fps, not rounded to 30.
    let dir = common::scratch("dataset-units");
    let path = dir.join("odd.bvh");
    let text = std::fs::read_to_string(
        common::shared_data()
            .unwrap()
            .join("bvh/games105_walk_forward.bvh"),
    )
    .unwrap();
    let at = text.find("Frame Time:").unwrap();
    let end = at + text[at..].find('\n').unwrap();
    let odd = format!("{}Frame Time: 0.0333333{}", &text[..at], &text[end..]);
    std::fs::write(&path, &odd).unwrap();
    let out = dir.join("a.zarr");
    let o = Options {
        scale: Scale::Auto,
        ..Options::default()
    };
    dataset::build(std::slice::from_ref(&path), &out, &o, &|_| {}).unwrap();
    let r = &manifest::read(&out.join("manifest.parquet")).unwrap()[0];
    assert!((r.fps.unwrap() - 1.0 / 0.0333333).abs() < 1e-9, "{r:?}");
    assert_eq!((r.units.as_deref(), r.scale), (Some("m"), Some(1.0)));
    // Resampled to 30 fps from that frame time: the core's resampling of the clip read
    // with it (times k / 30, the source's k * 0.0333333).
    let out30 = dir.join("b.zarr");
    let o30 = Options {
        fps: Some(30.0),
        ..Options::default()
    };
    dataset::build(std::slice::from_ref(&path), &out30, &o30, &|_| {}).unwrap();
    let r = &manifest::read(&out30.join("manifest.parquet")).unwrap()[0];
    let clip = parse_bvh(odd.as_bytes(), &ReadOptions::default())
        .unwrap()
        .clip;
    assert_eq!(
        r.frames,
        Some(clip.resample(30.0).unwrap().num_frames() as i64)
    );
    assert_eq!(r.fps, Some(30.0));
    // Refusals: a folder that is not a store, options out of range.
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("keep.txt"), "mine").unwrap();
    assert!(dataset::build(
        std::slice::from_ref(&path),
        &other,
        &Options::default(),
        &|_| {}
    )
    .is_err());
    assert!(other.join("keep.txt").exists());
    for bad in [
        Options {
            fps: Some(0.0),
            ..Options::default()
        },
        Options {
            window: Some((0, 1)),
            ..Options::default()
        },
        Options {
            scale: Scale::Fixed(-1.0),
            ..Options::default()
        },
        Options {
            chunk_frames: 0,
            ..Options::default()
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    // Resuming with other options is refused, the store left as it was.
    let o2 = Options {
        fps: Some(60.0),
        ..o.clone()
    };
    let err = dataset::build(std::slice::from_ref(&path), &out, &o2, &|_| {}).unwrap_err();
    assert!(err.to_string().contains("other options"), "{err}");
    assert!(
        Feature::parse_list("rot6d,positions").unwrap()
            == vec![
                Feature::Rot6d,
                Feature::PositionsWorld,
                Feature::PositionsLocal
            ]
    );
    assert!(Feature::parse_list("rot7d")
        .unwrap_err()
        .contains("unknown feature 'rot7d'"));
    let _ = Quat::IDENTITY;
}

#[test]
fn file_results_cross_processes_unchanged() {
    let Some(dir) = common::shared_data() else {
        return;
    };
    let o = Options {
        features: Feature::ALL.to_vec(),
        ..Options::default()
    };
    for f in [
        "bvh/games105_run_forward.bvh",
        "mesh/Fox.glb",
        "mesh/SimpleMorph.gltf",
    ] {
        let r = dataset::read_file(&dir.join(f), &o, &|_| false);
        let back = dataset::FileResult::from_bytes(&r.to_bytes(true)).unwrap();
        assert_eq!(back, r, "{f}");
    }
    assert!(dataset::FileResult::from_bytes(b"\x05\0\0\0\0\0\0\0{}").is_err());
}

#[test]
fn scan_plan_and_tasks_in_any_order_give_the_one_process_store() {
    // The cluster's way without a cluster: scans, the plan, write tasks run in
    // reverse order, each recomputing its clips from the files.
    let dir = common::scratch("dataset-tasks");
    let Some(files) = corpus(&dir) else { return };
    let o = Options {
        chunk_frames: 40,
        window: Some((16, 5)),
        fps: Some(50.0),
        ..Options::default()
    };
    let one = dir.join("one.zarr");
    dataset::build(&files, &one, &o, &|_| {}).unwrap();
    let tasks_out = dir.join("tasks.zarr");
    let mut b = dataset::Builder::open(&tasks_out, &o).unwrap();
    for f in &files {
        let scan = dataset::file::read_file_with(f, &o, &|h| b.is_known(h), false);
        let again = dataset::FileResult::from_bytes(&scan.to_bytes(false)).unwrap();
        b.add(&again);
    }
    let tasks = b.write_tasks(3);
    assert!(tasks.len() > 4);
    for t in tasks.iter().rev() {
        let t = dataset::store::WriteTask::from_json(&t.to_json()).unwrap();
        let m = dataset::store::write_task(&tasks_out, &o, &t).unwrap();
        let m = dataset::store::moments_from_json(&dataset::store::moments_to_json(&m)).unwrap();
        let g = b.groups.iter().position(|g| g.id == t.extent.id).unwrap();
        for (i, ms) in m {
            b.set_moments(g, i, ms);
        }
    }
    b.finish().unwrap();
    let (x, y) = (tree(&one), tree(&tasks_out));
    assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
    for (k, v) in &x {
        assert!(y[k] == *v, "{k} differs");
    }
    // A file changed after its scan: the task says so.
    let mut b = dataset::Builder::open(&dir.join("changed.zarr"), &o).unwrap();
    let walk = files[0].clone();
    b.add(&dataset::file::read_file_with(&walk, &o, &|_| false, false));
    let text = std::fs::read_to_string(&walk).unwrap();
    std::fs::write(
        &walk,
        text.replacen("Frame Time:", "Frame Time: 0.02\n#", 1),
    )
    .unwrap();
    let t = &b.write_tasks(100)[0];
    let err = dataset::store::write_task(&dir.join("changed.zarr"), &o, t).unwrap_err();
    assert!(err.to_string().contains("changed since"), "{err}");
}
