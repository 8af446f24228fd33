//! Skin on springs: the stepped springs against the damped oscillator's closed form
//! at every frame time, stability at stiff springs and long steps, settling, the
//! stiff and zero-strength limits, and a real character's tail.

mod common;

use osteon::deform::scene::pose_of;
use osteon::deform::{strength_from_joints, Jiggle, JiggleOptions};
use osteon::glam::Vec3;
use osteon::io::gltf::read_gltf;

/// The offset's response to a unit jump of the relative velocity at τ = 0:
/// `g(τ) = e^{−ζωτ} sin(ω_d τ)/ω_d` and its over- and critically damped forms.
fn impulse(f: f64, z: f64, tau: f64) -> f64 {
    if tau <= 0.0 {
        return 0.0;
    }
    let w = std::f64::consts::TAU * f;
    let decay = (-z * w * tau).exp();
    if (z - 1.0).abs() < 1e-12 {
        tau * decay
    } else if z < 1.0 {
        let wd = w * (1.0 - z * z).sqrt();
        decay * (wd * tau).sin() / wd
    } else {
        let s = w * (z * z - 1.0).sqrt();
        decay * (s * tau).sinh() / s
    }
}

#[test]
fn a_start_and_a_stop_against_the_closed_form_at_every_frame_time() {
    // The target starts at speed V along x at t = 0 and stops dead at t = 1: the
    // offset is −V g(t) + V g(t − 1) (superposed jumps of the relative velocity).
    let v = 2.0f64;
    for (f, z) in [(3.0, 0.2), (1.5, 1.0), (2.0, 2.5), (8.0, 0.05)] {
        for rate in [24.0f64, 30.0, 60.0, 240.0] {
            let dt = 1.0 / rate;
            let mut j = Jiggle::new(
                vec![1.0],
                JiggleOptions {
                    frequency: f as f32,
                    damping: z as f32,
                },
            )
            .unwrap();
            let mut out = [Vec3::ZERO];
            let frames = (3.0 * rate) as usize;
            let mut worst = 0.0f64;
            for k in 0..=frames {
                let t = k as f64 * dt;
                let y = v * t.min(1.0);
                j.step(&[Vec3::new(y as f32, 0.0, 0.0)], dt as f32, &mut out)
                    .unwrap();
                let want = -v * impulse(f, z, t) + v * impulse(f, z, t - 1.0);
                let got = (out[0].x as f64) - y;
                worst = worst.max((got - want).abs());
                assert!(out[0].y == 0.0 && out[0].z == 0.0);
            }
            let scale = v / (std::f64::consts::TAU * f);
            assert!(
                worst < 2e-4 * scale + 1e-6,
                "f {f} ζ {z} at {rate} fps: {worst} off (scale {scale})"
            );
        }
    }
}

#[test]
fn stiff_springs_and_long_steps_stay_bounded_and_settle() {
    // Jerky targets (jumps of a unit every frame) with springs far stiffer than the
    // frame rate: the offset never exceeds what the target jumped.
    let mut rng = 1u64;
    let mut next = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f32 / (1u64 << 53) as f32 - 0.5
    };
    for (f, z, dt) in [
        (1000.0, 0.01, 1.0 / 24.0),
        (50.0, 0.1, 0.5),
        (0.5, 0.05, 1.0 / 240.0),
        (5.0, 1e-3, 1.0 / 24.0),
    ] {
        let mut j = Jiggle::new(
            vec![1.0; 4],
            JiggleOptions {
                frequency: f,
                damping: z,
            },
        )
        .unwrap();
        let mut out = [Vec3::ZERO; 4];
        for _ in 0..2000 {
            let t: Vec<Vec3> = (0..4).map(|_| Vec3::new(next(), next(), next())).collect();
            j.step(&t, dt, &mut out).unwrap();
            for (o, t) in out.iter().zip(&t) {
                assert!(o.is_finite());
                // |u| is at most the largest velocity jump over ω_d-ish: bounded by a
                // few units for unit jumps at any of these settings.
                assert!(
                    (*o - *t).length() < 50.0,
                    "f {f} ζ {z} dt {dt}: offset {}",
                    (*o - *t).length()
                );
            }
        }
        // Then the target stops: the springs come to rest on it.
        let still = vec![Vec3::ONE; 4];
        let settle = (60.0 / (z as f64 * f as f64)).max(10.0) / dt as f64;
        for _ in 0..(settle as usize) {
            j.step(&still, dt, &mut out).unwrap();
        }
        assert!(
            out.iter().all(|o| (*o - Vec3::ONE).length() < 1e-4),
            "f {f} ζ {z}: {out:?}"
        );
    }
}

#[test]
fn a_stiff_spring_or_no_strength_is_the_skinned_mesh() {
    let mut stiff = Jiggle::new(
        vec![1.0; 3],
        JiggleOptions {
            frequency: f32::INFINITY,
            damping: 0.5,
        },
    )
    .unwrap();
    let mut none = Jiggle::new(vec![0.0; 3], JiggleOptions::default()).unwrap();
    let (mut a, mut b) = ([Vec3::ZERO; 3], [Vec3::ZERO; 3]);
    for k in 0..100 {
        let t: Vec<Vec3> = (0..3)
            .map(|i| Vec3::new((k * k) as f32 * 0.01, i as f32, (k as f32).sin()))
            .collect();
        stiff.step(&t, 1.0 / 30.0, &mut a).unwrap();
        none.step(&t, 1.0 / 30.0, &mut b).unwrap();
        assert_eq!(a.as_slice(), t.as_slice());
        assert_eq!(b.as_slice(), t.as_slice());
    }
}

#[test]
fn refusals() {
    let o = JiggleOptions::default();
    for bad in [
        JiggleOptions {
            frequency: 0.0,
            ..o
        },
        JiggleOptions {
            frequency: f32::NAN,
            ..o
        },
        JiggleOptions { damping: 0.0, ..o },
        JiggleOptions {
            damping: f32::INFINITY,
            ..o
        },
    ] {
        assert!(Jiggle::new(vec![1.0], bad).is_err(), "{bad:?}");
    }
    assert!(Jiggle::new(vec![1.5], o)
        .unwrap_err()
        .to_string()
        .contains("vertex 0"));
    let mut j = Jiggle::new(vec![1.0; 2], o).unwrap();
    let mut out = [Vec3::ZERO; 2];
    assert!(j.step(&[Vec3::ZERO], 0.1, &mut out).is_err());
    assert!(j.step(&[Vec3::ZERO; 2], -0.1, &mut out).is_err());
    assert!(j.step(&[Vec3::ZERO; 2], f32::NAN, &mut out).is_err());
}

#[test]
fn the_foxs_tail_sways_and_settles_at_any_frame_time() {
    let Some(data) = common::shared_data() else {
        return;
    };
    let g = read_gltf(data.join("mesh/Fox.glb")).unwrap();
    let asset = g.meshes.iter().find(|m| m.weights.is_some()).unwrap();
    let skin = &g.skins[asset.skin.unwrap()];
    let rig = asset.rig(skin).unwrap();
    let tail: Vec<(usize, f32)> = ["b_Tail01_012", "b_Tail02_013", "b_Tail03_014"]
        .iter()
        .map(|n| (skin.skeleton.find(n).unwrap(), 1.0))
        .collect();
    let strength = strength_from_joints(rig.weights, &tail);
    let moving = strength.iter().filter(|&&s| s > 0.0).count();
    assert!(
        moving > 50 && moving < asset.mesh.num_vertices() / 2,
        "{moving} tail vertices"
    );
    let diag = asset.mesh.diagonal();
    let run = skin.animation("Run").unwrap().clip.duration();
    let mut peaks = Vec::new();
    for rate in [24.0, 60.0, 240.0] {
        let mut j = Jiggle::new(strength.clone(), JiggleOptions::default()).unwrap();
        let mut out = vec![Vec3::ZERO; strength.len()];
        let mut peak = 0.0f32;
        // Three loops of the run, then the last frame held for ten seconds.
        let frames = (3.0 * run * rate) as usize;
        let hold = (10.0 * rate) as usize;
        for k in 0..frames + hold {
            let t = (k.min(frames) as f64 / rate) % run;
            let skinned = rig
                .deform(
                    pose_of(skin, Some("Run"), t).as_ref(),
                    osteon::skin::Method::Lbs,
                )
                .unwrap();
            j.step(&skinned.positions, 1.0 / rate as f32, &mut out)
                .unwrap();
            for (v, (o, s)) in out.iter().zip(&skinned.positions).enumerate() {
                let d = (*o - *s).length();
                assert!(d.is_finite());
                if strength[v] == 0.0 {
                    assert_eq!(o, s, "vertex {v} has no strength and must not move");
                }
                peak = peak.max(d);
            }
        }
        let rest = out
            .iter()
            .zip(
                &rig.deform(
                    pose_of(skin, Some("Run"), (frames as f64 / rate) % run).as_ref(),
                    osteon::skin::Method::Lbs,
                )
                .unwrap()
                .positions,
            )
            .map(|(o, s)| (*o - *s).length())
            .fold(0.0f32, f32::max);
        println!("Fox Run at {rate} fps: tail lags up to {:.2} % of the diagonal, {:.1e} after 10 s still", 100.0 * peak / diag, rest / diag);
        assert!(
            peak > 1e-3 * diag && peak < 0.2 * diag,
            "{rate} fps: peak {peak}"
        );
        assert!(
            rest < 1e-4 * diag,
            "{rate} fps: {rest} after ten seconds still"
        );
        peaks.push(peak);
    }
    // The same motion at every rate, to the sampling of the clip: peaks agree.
    let (lo, hi) = peaks
        .iter()
        .fold((f32::INFINITY, 0.0f32), |(l, h), p| (l.min(*p), h.max(*p)));
    assert!(hi < 1.5 * lo, "peaks {peaks:?} differ between frame rates");
}

#[test]
fn the_cylinders_swing_lags_alike_at_every_frame_rate_and_settles() {
    let traces: Vec<Vec<(f32, f32)>> = [24.0, 60.0, 240.0]
        .iter()
        .map(|&f| osteon::builtin::jiggle_trace(f).unwrap())
        .collect();
    let peak = traces[2].iter().map(|p| p.1).fold(0.0f32, f32::max);
    assert!(peak > 0.05, "the top lags {peak}: the swing should show");
    // At every 24 fps step, the 240 fps trace at the same time (every tenth step).
    for (k, &(t, lag)) in traces[0].iter().enumerate() {
        let (t2, fine) = traces[2][10 * k];
        assert!((t - t2).abs() < 1e-4);
        assert!(
            (lag - fine).abs() < 0.06 * peak,
            "t {t}: {lag} at 24 fps, {fine} at 240"
        );
        let (_, mid) = traces[1][(k as f32 * 2.5).round() as usize];
        if k % 2 == 0 {
            assert!(
                (mid - fine).abs() < 0.06 * peak,
                "t {t}: {mid} at 60 fps, {fine} at 240"
            );
        }
    }
    for t in &traces {
        assert!(
            t.last().unwrap().1 < 0.03 * peak,
            "still lagging after three seconds"
        );
    }
    let mesh = osteon::builtin::jiggle_mesh().unwrap();
    assert!(mesh.validate().is_ok());
}
