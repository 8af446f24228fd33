//! Pictures of any mesh, drawn by a small software rasteriser (z-buffer, Lambert
//! shading, a colour a vertex): `osteon fit-rig --png` shows a fitted rig with them.
//! [`fill`] is the triangle filler the cylinder pictures share.

use glam::{Mat4, Vec3};

/// One mesh of a picture: positions, triangles (3 indices each), a colour a vertex.
pub type PictureMesh<'a> = (&'a [Vec3], &'a [u32], &'a [[u8; 3]]);

/// Meshes side by side in one PNG of `width` x `height`: each `(positions, triangles,
/// colours)` seen from the front (+Z toward the camera, Y up), framed on its own
/// bounds in its share of the width; a triangle takes its first vertex's colour.
pub fn meshes_picture(sides: &[PictureMesh<'_>], width: usize, height: usize) -> Vec<u8> {
    // Turned a little about Y and X, so that depth shows.
    let view = Mat4::from_rotation_x(0.25) * Mat4::from_rotation_y(-0.5);
    meshes_picture_from(sides, width, height, view)
}

/// [`meshes_picture`] seen through `view` (a rotation applied to every mesh before it
/// is drawn looking down -Z).
pub fn meshes_picture_from(
    sides: &[PictureMesh<'_>],
    width: usize,
    height: usize,
    view: Mat4,
) -> Vec<u8> {
    let mut rgb = vec![[245u8, 245, 240]; width * height];
    let mut depth = vec![f32::INFINITY; width * height];
    let n = sides.len().max(1);
    let light = Vec3::new(-0.3, 0.6, 0.75).normalize();
    for (k, (positions, triangles, colors)) in sides.iter().enumerate() {
        let seen: Vec<Vec3> = positions
            .iter()
            .map(|&p| view.transform_point3(p))
            .collect();
        let (lo, hi) = seen.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(a, b), &p| (a.min(p), b.max(p)),
        );
        if positions.is_empty() || !lo.is_finite() {
            continue;
        }
        let cell = width as f32 / n as f32;
        let scale =
            0.9 * (cell / (hi.x - lo.x).max(1e-9)).min(height as f32 / (hi.y - lo.y).max(1e-9));
        let centre = (lo + hi) * 0.5;
        let cx = cell * (k as f32 + 0.5);
        let project = |q: Vec3| {
            Vec3::new(
                cx + (q.x - centre.x) * scale,
                height as f32 * 0.5 - (q.y - centre.y) * scale,
                -q.z,
            )
        };
        for t in triangles.chunks_exact(3) {
            let q = [
                seen[t[0] as usize],
                seen[t[1] as usize],
                seen[t[2] as usize],
            ];
            let normal = (q[1] - q[0]).cross(q[2] - q[0]).normalize_or_zero();
            // Both sides lit alike (meshes are not always closed or wound one way).
            let lit = normal.dot(light).abs() * 0.75 + 0.25;
            let base = colors[t[0] as usize];
            let color = base.map(|c| (c as f32 * lit).min(255.0) as u8);
            let s: Vec<Vec3> = q.iter().map(|&x| project(x)).collect();
            fill(&mut rgb, &mut depth, width, &s, color);
        }
    }
    crate::io::png::encode_rgb(width, height, &rgb)
}

/// A fitted rig ([`crate::deform::ssdr`]) in a 640 x 320 PNG: its rest mesh
/// (`triangles`) coloured by each vertex's main bone (left), and its frame `t` coloured
/// by the distance to `sequence_frame`, the sequence's frame `t` (right; red at 0.5 %
/// of the rest's diagonal).
pub fn fit_picture(
    fit: &crate::deform::FittedRig,
    triangles: &[u32],
    sequence_frame: &[Vec3],
    t: usize,
) -> Vec<u8> {
    let rest = crate::mesh::Mesh {
        positions: fit.rest.clone(),
        ..Default::default()
    };
    let diag = rest.diagonal().max(f32::MIN_POSITIVE);
    let bones: Vec<[u8; 3]> = (0..fit.rest.len())
        .map(|v| label_color(fit.weights.vertex(v).next().map_or(0, |(j, _)| j)))
        .collect();
    let frame = fit.frame(t);
    let error: Vec<[u8; 3]> = frame
        .iter()
        .zip(sequence_frame)
        .map(|(a, b)| heat_color((*a - *b).length() / (0.005 * diag)))
        .collect();
    meshes_picture(
        &[(&fit.rest, triangles, &bones), (&frame, triangles, &error)],
        640,
        320,
    )
}

/// A colour for label `k`, well apart from its neighbours' (golden-ratio hues).
pub fn label_color(k: usize) -> [u8; 3] {
    let h = (k as f32 * 0.618_034).fract() * 6.0;
    let x = 1.0 - (h % 2.0 - 1.0).abs();
    let (r, g, b) = match h as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [r, g, b].map(|c: f32| (60.0 + 170.0 * c) as u8)
}

/// Blue (0) through green to red (1): an error as a colour.
pub fn heat_color(w: f32) -> [u8; 3] {
    let w = w.clamp(0.0, 1.0);
    [3.0, 2.0, 1.0].map(|c: f32| ((1.5 - (4.0 * w - c).abs()).clamp(0.0, 1.0) * 235.0 + 20.0) as u8)
}

/// Fills a triangle given in screen space (x, y, depth), nearest wins.
pub(super) fn fill(
    rgb: &mut [[u8; 3]],
    depth: &mut [f32],
    width: usize,
    s: &[Vec3],
    color: [u8; 3],
) {
    let height = rgb.len() / width;
    // The pixels the triangle's coordinate `c` spans, clipped to `0..size`.
    let span = |c: fn(&Vec3) -> f32, size: usize| {
        let lo = s.iter().map(c).fold(f32::MAX, f32::min).max(0.0) as usize;
        let hi = s
            .iter()
            .map(c)
            .fold(f32::MIN, f32::max)
            .min(size as f32 - 1.0) as usize;
        (lo, hi)
    };
    let ((x0, x1), (y0, y1)) = (span(|p| p.x, width), span(|p| p.y, height));
    let area = (s[1].x - s[0].x) * (s[2].y - s[0].y) - (s[2].x - s[0].x) * (s[1].y - s[0].y);
    if area.abs() < 1e-9 {
        return;
    }
    for y in y0..=y1 {
        for x in x0..=x1 {
            let (px, py) = (x as f32 + 0.5, y as f32 + 0.5);
            let e = |a: Vec3, b: Vec3| ((b.x - a.x) * (py - a.y) - (px - a.x) * (b.y - a.y)) / area;
            let (w0, w1, w2) = (e(s[1], s[2]), e(s[2], s[0]), e(s[0], s[1]));
            if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                continue;
            }
            let z = w0 * s[0].z + w1 * s[1].z + w2 * s[2].z;
            let i = y * width + x;
            if z < depth[i] {
                depth[i] = z;
                rgb[i] = color;
            }
        }
    }
}
