//! Skin on springs on the skinned cylinder: its upper bone swings 90 degrees in half a
//! second and stops; the upper half's skin (strength rising to 1 at the top) lags,
//! overshoots and settles. The picture plots the top ring's offset from its skinned
//! position over time, stepped at 24, 60 and 240 frames a second: one curve, whatever
//! the rate, and flat once the spring has settled.

use crate::deform::jiggle::{Jiggle, JiggleOptions};
use glam::{Quat, Vec3};

/// The swing: 90 degrees about Z over `SWING` seconds (smoothstep), then still.
const SWING: f32 = 0.5;
/// Seconds shown.
const SHOWN: f32 = 3.0;

/// The top ring's mean offset (length, in the cylinder's units) at each step of
/// `1/fps` over [`SHOWN`] seconds: what the picture and the tests plot.
pub fn jiggle_trace(fps: f32) -> Result<Vec<(f32, f32)>, String> {
    Ok(swing(fps, |_, _| ())?.0)
}

/// The cylinder with its skin on springs at the step where the top ring lags most
/// (30 frames a second).
pub fn jiggle_mesh() -> Result<crate::mesh::Mesh, String> {
    let mut most: (f32, Vec<Vec3>) = (-1.0, Vec::new());
    let (_, mut mesh) = swing(30.0, |lag, shown| {
        if lag > most.0 {
            most = (lag, shown.to_vec());
        }
    })?;
    mesh.positions = most.1;
    mesh.compute_normals();
    Ok(mesh)
}

/// Steps the swing at `fps`, calling `each(lag, shown positions)` every step; the
/// trace and the rest mesh.
fn swing(
    fps: f32,
    mut each: impl FnMut(f32, &[Vec3]),
) -> Result<(Vec<(f32, f32)>, crate::mesh::Mesh), String> {
    let c = super::cylinder(33, 32);
    let top = c
        .mesh
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::MIN, f32::max);
    let strength: Vec<f32> = c
        .mesh
        .positions
        .iter()
        .map(|p| (p.y / top).clamp(0.0, 1.0).powi(2))
        .collect();
    let ring: Vec<usize> = (0..c.mesh.num_vertices())
        .filter(|&v| c.mesh.positions[v].y > top - 1e-4)
        .collect();
    let mut springs = Jiggle::new(
        strength,
        JiggleOptions {
            frequency: 2.0,
            damping: 0.15,
        },
    )
    .map_err(|e| e.to_string())?;
    let n = c.mesh.num_vertices();
    let (mut skinned, mut shown) = (vec![Vec3::ZERO; n], vec![Vec3::ZERO; n]);
    let mut out = Vec::new();
    let steps = (SHOWN * fps).round() as usize;
    for k in 0..=steps {
        let t = k as f32 / fps;
        let s = (t / SWING).clamp(0.0, 1.0);
        let angle = std::f32::consts::FRAC_PI_2 * s * s * (3.0 - 2.0 * s);
        let pal = c.palette(Quat::from_rotation_z(angle));
        crate::skin::lbs(
            &pal,
            &c.weights,
            &c.mesh.positions,
            &[],
            &mut skinned,
            &mut [],
            crate::skin::NormalMode::Rigid,
        )
        .map_err(|e| e.to_string())?;
        springs
            .step(&skinned, 1.0 / fps, &mut shown)
            .map_err(|e| e.to_string())?;
        let lag = ring
            .iter()
            .map(|&v| (shown[v] - skinned[v]).length())
            .sum::<f32>()
            / ring.len() as f32;
        each(lag, &shown);
        out.push((t, lag));
    }
    Ok((out, c.mesh))
}

/// The picture: 720 x 320 PNG, time across (0 to 3 s), the top ring's offset up; the
/// traces at 24 (blue, thick), 60 (green) and 240 (red, thin) frames a second.
pub fn jiggle_picture() -> Result<Vec<u8>, String> {
    let (w, h) = (720usize, 320usize);
    let mut rgb = vec![[250u8, 250, 246]; w * h];
    let traces = [
        (24.0, [40u8, 90, 200], 3i32),
        (60.0, [40, 160, 70], 2),
        (240.0, [210, 50, 40], 1),
    ];
    let data: Vec<Vec<(f32, f32)>> = traces
        .iter()
        .map(|t| jiggle_trace(t.0))
        .collect::<Result<_, _>>()?;
    let top = data.iter().flatten().map(|p| p.1).fold(1e-9f32, f32::max);
    let (left, right, up, down) = (40.0f32, 10.0f32, 12.0f32, 30.0f32);
    let px = |t: f32, v: f32| {
        (
            left + (w as f32 - left - right) * t / SHOWN,
            h as f32 - down - (h as f32 - up - down) * v / top,
        )
    };
    let mut dot = |x: f32, y: f32, c: [u8; 3], r: i32| {
        for dy in -r..=r {
            for dx in -r..=r {
                let (i, j) = (x.round() as i32 + dx, y.round() as i32 + dy);
                if i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h {
                    rgb[j as usize * w + i as usize] = c;
                }
            }
        }
    };
    // Axes: time along the bottom (a tick a second), offset up the left; the swing's end.
    let (x0, y0) = px(0.0, 0.0);
    let (x1, y1) = px(SHOWN, top);
    for k in 0..=((x1 - x0) as usize) {
        dot(x0 + k as f32, y0, [90, 90, 90], 0);
    }
    for k in 0..=((y0 - y1) as usize) {
        dot(x0, y0 - k as f32, [90, 90, 90], 0);
    }
    for s in 0..=(SHOWN as usize) {
        let (x, _) = px(s as f32, 0.0);
        for k in 0..6 {
            dot(x, y0 + k as f32, [90, 90, 90], 0);
        }
    }
    let (xs, _) = px(SWING, 0.0);
    for k in (0..((y0 - y1) as usize)).step_by(4) {
        dot(xs, y0 - k as f32, [170, 170, 170], 0);
    }
    for ((_, color, r), trace) in traces.iter().zip(&data) {
        for pair in trace.windows(2) {
            let (a, b) = (px(pair[0].0, pair[0].1), px(pair[1].0, pair[1].1));
            let n = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as usize).max(1);
            for k in 0..=n {
                let f = k as f32 / n as f32;
                dot(a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f, *color, *r);
            }
        }
    }
    Ok(crate::io::png::encode_rgb(w, h, &rgb))
}
