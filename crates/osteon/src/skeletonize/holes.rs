//! Holes closed by fans: each loop of border edges (edges of one triangle) gets a
//! vertex at its centroid and a triangle from every border edge to it, turned
//! against the edge's triangle so that orientation stays consistent. A neck
//! opening, the end of a sleeve or a cut-off tube then contracts as a closed surface
//! would; the contraction needs no exact shape of the patch, only that it be closed.

use glam::DVec3;
use std::collections::HashMap;

/// Closes the border loops of `(pos, tris)` in place; returns how many were closed.
/// `None` (and nothing changed) when a border vertex has several border edges out
/// (the loops cannot be told apart: a non-manifold border).
pub fn close_holes(pos: &mut Vec<DVec3>, tris: &mut Vec<[u32; 3]>) -> Option<usize> {
    // Directed edges; a border edge is one whose reverse is in no triangle.
    let mut count: HashMap<(u32, u32), u32> = HashMap::new();
    for &[a, b, c] in tris.iter() {
        for e in [(a, b), (b, c), (c, a)] {
            *count.entry(e).or_default() += 1;
        }
    }
    // Border edges run the same way as their triangle; the patch runs them back.
    let mut next: HashMap<u32, u32> = HashMap::new();
    for (&(a, b), _) in count
        .iter()
        .filter(|(e, _)| !count.contains_key(&(e.1, e.0)))
    {
        if next.insert(a, b).is_some() {
            return None;
        }
    }
    let mut loops = 0;
    let mut starts: Vec<u32> = next.keys().copied().collect();
    starts.sort_unstable();
    let mut seen: HashMap<u32, bool> = HashMap::new();
    for s in starts {
        if seen.contains_key(&s) {
            continue;
        }
        let mut ring = vec![s];
        seen.insert(s, true);
        let mut cur = next[&s];
        while cur != s {
            if seen.insert(cur, true).is_some() {
                return None;
            }
            ring.push(cur);
            cur = *next.get(&cur)?;
        }
        if ring.len() < 3 {
            continue;
        }
        let centre = ring.iter().map(|&i| pos[i as usize]).sum::<DVec3>() / ring.len() as f64;
        let c = pos.len() as u32;
        pos.push(centre);
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            tris.push([b, a, c]);
        }
        loops += 1;
    }
    Some(loops)
}
