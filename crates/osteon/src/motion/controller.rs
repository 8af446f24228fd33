//! A character you steer (Clavet 2016; Holden's controller as the reference design):
//! what the player asks for drives a simulated point on the floor, and every
//! `search_every` seconds the database is searched for the frame whose features best
//! match the pose playing now and the trajectory the simulation predicts; playback
//! switches there, inertialized ([`super::inertialize`]), so that it never pops.
//!
//! The simulation is Holden's spring character: its velocity follows the asked one
//! and its facing the asked facing as critically damped springs of half-life `h`,
//! whose closed forms also give where it will be `20, 40, 60` frames on (the query's
//! trajectory, in the character's space). The character itself moves as the played
//! capture moves it (each frame's own step in character space, so the feet do not
//! slide), pulled towards the simulation by at most a quarter of its own step
//! ("adjustment"),
//! and the simulation is kept within a reach of it ("clamping"), so neither runs away.

use super::align::{angle_diff, FloorAlign};
use super::features::{to_local, MatchingDatabase, FEATURES, GROUPS};
use super::inertialize::{Inertializer, PoseMotion};
use super::search::SearchScratch;
use crate::clip::Clip;
use glam::{Quat, Vec3};
use std::f32::consts::LN_2;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerOptions {
    /// Seconds between searches.
    pub search_every: f32,
    /// Half-life of the inertialization offsets, seconds (0: switches pop).
    pub halflife: f32,
    /// Half-life of the simulation's velocity and facing springs.
    pub sim_halflife: f32,
    /// Half-life of the character's pull towards the simulation.
    pub adjust_halflife: f32,
    /// How far the simulation may lead the character, in rest sizes (the rest
    /// joints' box diagonal).
    pub reach: f32,
    /// The most the pull towards the simulation adds to the capture's own step, as a
    /// fraction of it (what the feet slide by at most).
    pub pull: f32,
    /// A best match on the playing clip within this many frames of the playing
    /// frame counts as going on (no switch).
    pub same_within: usize,
}

impl Default for ControllerOptions {
    fn default() -> Self {
        ControllerOptions {
            search_every: 0.1,
            halflife: 0.1,
            sim_halflife: 0.27,
            adjust_halflife: 0.2,
            reach: 0.3,
            pull: 0.25,
            same_within: 10,
        }
    }
}

/// What the player asks for: a velocity over the floor (the clips' units a second)
/// and a facing (radians about +Y, 0 facing +Z); without one the character faces
/// where it goes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Steer {
    pub velocity: Vec3,
    pub facing: Option<f32>,
}

/// Holden's spring character on the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Simulation {
    pub position: Vec3,
    pub velocity: Vec3,
    pub acceleration: Vec3,
    pub facing: f32,
    pub turning: f32,
}

impl Simulation {
    /// The state `t` seconds on, the goals held (exact: the springs' closed forms).
    pub fn after(
        &self,
        goal_velocity: Vec3,
        goal_facing: f32,
        halflife: f32,
        t: f32,
    ) -> Simulation {
        let y = 2.0 * LN_2 / halflife.max(1e-4);
        let e = (-y * t).exp();
        let j0 = self.velocity - goal_velocity;
        let j1 = self.acceleration + j0 * y;
        let position = e * ((-j1 / (y * y)) + ((-j0 - j1 * t) / y))
            + j1 / (y * y)
            + j0 / y
            + goal_velocity * t
            + self.position;
        let velocity = e * (j0 + j1 * t) + goal_velocity;
        let acceleration = e * (self.acceleration - j1 * y * t);
        let a0 = angle_diff(self.facing, goal_facing);
        let a1 = self.turning + a0 * y;
        Simulation {
            position,
            velocity,
            acceleration,
            facing: goal_facing + e * (a0 + a1 * t),
            turning: e * (self.turning - a1 * y * t),
        }
    }
}

/// A character playing a database, steered.
#[derive(Debug, Clone)]
pub struct Controller {
    pub options: ControllerOptions,
    /// The global frame playing.
    pub frame: usize,
    /// Where the character is: its character space in the world.
    pub character: FloorAlign,
    pub simulation: Simulation,
    /// Switches so far.
    pub switches: usize,
    inertializer: Inertializer,
    since_search: f32,
    reach: f32,
    scratch: SearchScratch,
    found: Vec<(f32, usize)>,
    src: PoseMotion,
    dst: PoseMotion,
    next: PoseMotion,
    query: [f32; FEATURES],
    limit: f32,
}

impl Controller {
    /// A character at the world's origin facing +Z, playing the database's first row.
    pub fn new(db: &MatchingDatabase, options: ControllerOptions) -> Controller {
        let joints = db.clips[0].num_joints();
        let height = crate::rig::rest_size(db.clips[0].skeleton());
        Controller {
            options,
            frame: db.rows[0],
            character: FloorAlign::IDENTITY,
            simulation: Simulation {
                position: Vec3::ZERO,
                velocity: Vec3::ZERO,
                acceleration: Vec3::ZERO,
                facing: 0.0,
                turning: 0.0,
            },
            switches: 0,
            inertializer: Inertializer::new(joints, options.halflife),
            since_search: f32::INFINITY,
            reach: options.reach * height,
            scratch: SearchScratch::default(),
            found: Vec::with_capacity(16),
            src: PoseMotion::new(joints),
            dst: PoseMotion::new(joints),
            next: PoseMotion::new(joints),
            query: [0.0; FEATURES],
            limit: f32::INFINITY,
        }
    }

    /// One frame of the database's frame time: the simulation moves towards `steer`,
    /// the search runs when it is due, and the pose played is written to `rotations`
    /// and `translations` (local, the root in the world).
    pub fn step(
        &mut self,
        db: &MatchingDatabase,
        steer: &Steer,
        rotations: &mut [Quat],
        translations: &mut [Vec3],
    ) {
        let dt = db.frame_time as f32;
        let o = self.options;
        let goal_v = Vec3::new(steer.velocity.x, 0.0, steer.velocity.z);
        let goal_facing = steer
            .facing
            .unwrap_or(if goal_v.length() > 1e-3 * self.reach {
                goal_v.x.atan2(goal_v.z)
            } else {
                self.simulation.facing
            });
        self.simulation = self
            .simulation
            .after(goal_v, goal_facing, o.sim_halflife, dt);

        let (clip, f) = db.locate(self.frame);
        let at_end = db.row_of(clip, f + 1).is_none();
        self.since_search += dt;
        let mut target = self.frame + 1;
        if at_end || self.since_search >= o.search_every {
            self.since_search = 0.0;
            self.fill_query(db, goal_v, goal_facing);
            // Only what beats going on in the clip is worth a switch (Holden's search
            // starts from that cost): the search looks for nothing worse.
            self.limit = match db.row_of(clip, f + 1) {
                Some(next) => {
                    let r = db.row(next);
                    r.iter()
                        .zip(&self.query)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum()
                }
                None => f32::INFINITY,
            };
            let k = if at_end { 16 } else { 1 };
            db.index.nearest_within(
                &self.query,
                k,
                self.limit,
                &mut self.scratch,
                &mut self.found,
            );
            let near = |g: usize| db.locate(g).0 == clip && g.abs_diff(self.frame) <= o.same_within;
            // At a clip's end the playing stretch cannot go on: the best elsewhere.
            let pick = self
                .found
                .iter()
                .map(|&(_, r)| db.rows[r])
                .find(|&g| !(at_end && near(g)))
                .or_else(|| {
                    // A tiny database: the next clip's first row.
                    at_end.then(|| db.rows[db.row_starts[(clip + 1) % (db.row_starts.len() - 1)]])
                });
            if let Some(g) = pick.filter(|&g| !near(g) || at_end) {
                db.motion_at(target, &mut self.src, &mut self.next);
                db.motion_at(g, &mut self.dst, &mut self.next);
                self.inertializer.transition(&self.src, &self.dst);
                target = g;
                self.switches += 1;
            }
        }
        self.inertializer.update(dt);
        self.frame = target;

        // The character moves as the capture does, pulled towards the simulation.
        let step = db.step_into(target);
        self.character = self.character.then_after(&step);
        let rate = 1.0 - (-LN_2 * dt / o.adjust_halflife.max(1e-4)).exp();
        let here = Vec3::new(self.character.x, 0.0, self.character.z);
        let gap = self.simulation.position - here;
        let stride = Vec3::new(step.x, 0.0, step.z).length();
        let pull = (gap * rate).clamp_length_max(o.pull * stride);
        self.character.x += pull.x;
        self.character.z += pull.z;
        let turn = angle_diff(self.simulation.facing, self.character.angle) * rate;
        let most = o.pull * step.angle.abs() + 0.5 * dt;
        self.character.angle += turn.clamp(-most, most);
        let here = Vec3::new(self.character.x, 0.0, self.character.z);
        let lead = self.simulation.position - here;
        if lead.length() > self.reach {
            self.simulation.position = here + lead * (self.reach / lead.length());
        }

        // The pose: the frame in character space, offsets added, put in the world.
        let (c, f) = db.locate(target);
        let p = db.clips[c].frame(f);
        let cs = &db.characters[target];
        let root = db.body.root;
        for j in 0..rotations.len() {
            let (r, t) = if j == root {
                (
                    Quat::from_rotation_y(-cs.angle) * p.rotations[j],
                    to_local(cs, p.translations[j]),
                )
            } else {
                (p.rotations[j], p.translations[j])
            };
            let (r, t) = self.inertializer.apply(j, r, t);
            if j == root {
                rotations[j] = (self.character.rotation() * r).normalize();
                translations[j] = self.character.apply(t);
            } else {
                rotations[j] = r;
                translations[j] = t;
            }
        }
    }

    /// The last query searched for (normalised features), and the squared distance
    /// of going on in the clip (the search's limit; infinite at a clip's end).
    pub fn last_search(&self) -> (&[f32; FEATURES], f32) {
        (&self.query, self.limit)
    }

    /// The query: the playing frame's pose features, and the trajectory the
    /// simulation predicts, in the character's space, normalised.
    fn fill_query(&mut self, db: &MatchingDatabase, goal_v: Vec3, goal_facing: f32) {
        let (clip, f) = db.locate(self.frame);
        let row = db.row_of(clip, f).expect("the playing frame has a row");
        let traj = GROUPS[3].1;
        self.query[..traj].copy_from_slice(&db.row(row)[..traj]);
        let mut raw = [0f32; FEATURES];
        let dt = db.frame_time as f32;
        for (i, &h) in db.options.horizons.iter().enumerate() {
            let s = self.simulation.after(
                goal_v,
                goal_facing,
                self.options.sim_halflife,
                h as f32 * dt,
            );
            let p = to_local(&self.character, s.position);
            raw[traj + 2 * i] = p.x;
            raw[traj + 2 * i + 1] = p.z;
            let a = s.facing - self.character.angle;
            raw[traj + 6 + 2 * i] = a.sin();
            raw[traj + 6 + 2 * i + 1] = a.cos();
        }
        for d in traj..FEATURES {
            self.query[d] = (raw[d] - db.mean[d]) / db.scale[d];
        }
    }
}

impl MatchingDatabase {
    /// The walking and running speeds of the captures (the clips' units a second),
    /// what a stick pushed all the way asks for: the median and the 95th percentile of
    /// the rows' root speeds over the floor, among those faster than a tenth of the
    /// rest size a second (standing still is not walking slowly).
    pub fn walk_and_run_speeds(&self) -> (f32, f32) {
        let size = crate::rig::rest_size(self.clips[0].skeleton());
        let mut moving: Vec<f32> = self
            .rows
            .iter()
            .map(|&g| {
                let s = self.step_into(g + 1);
                Vec3::new(s.x, 0.0, s.z).length() / self.frame_time as f32
            })
            .filter(|&v| v.is_finite() && v > 0.1 * size)
            .collect();
        moving.sort_by(f32::total_cmp);
        let at = |q: f32| {
            let i = ((moving.len() as f32 * q) as usize).min(moving.len().saturating_sub(1));
            moving.get(i).copied()
        };
        (
            at(0.5).unwrap_or(0.6 * size),
            at(0.95).unwrap_or(1.5 * size),
        )
    }

    /// How the character space moves into global frame `g` (from the frame before it
    /// in its clip; a clip's first frame takes the step after it).
    pub fn step_into(&self, g: usize) -> FloorAlign {
        let (c, f) = self.locate(g);
        let (a, b) = if f > 0 {
            (g - 1, g)
        } else {
            let last = self.starts[c + 1] - 1;
            (g, (g + 1).min(last))
        };
        let (a, b) = (&self.characters[a], &self.characters[b]);
        let t = to_local(a, Vec3::new(b.x, 0.0, b.z));
        FloorAlign {
            angle: angle_diff(b.angle, a.angle),
            x: t.x,
            z: t.z,
        }
    }

    /// Global frame `g` in its character space, and how fast it moves, into `out`
    /// (`scratch` holds the next frame).
    pub fn motion_at(&self, g: usize, out: &mut PoseMotion, scratch: &mut PoseMotion) {
        let last = self.starts[self.locate(g).0 + 1] - 1;
        let (a, b) = if g < last { (g, g + 1) } else { (g - 1, g) };
        self.local_pose(a, out);
        self.local_pose(b, scratch);
        out.set_velocities(
            &scratch.rotations,
            &scratch.positions,
            self.frame_time as f32,
        );
        if b == g {
            std::mem::swap(&mut out.rotations, &mut scratch.rotations);
            std::mem::swap(&mut out.positions, &mut scratch.positions);
        }
    }

    /// Global frame `g`'s local pose, the root in its character space.
    fn local_pose(&self, g: usize, out: &mut PoseMotion) {
        let (c, f) = self.locate(g);
        let p = self.clips[c].frame(f);
        let cs = &self.characters[g];
        out.rotations.copy_from_slice(p.rotations);
        out.positions.copy_from_slice(p.translations);
        let r = self.body.root;
        out.rotations[r] = Quat::from_rotation_y(-cs.angle) * p.rotations[r];
        out.positions[r] = to_local(cs, p.translations[r]);
    }
}

/// What a steered run did: the character's space, the simulation's position each
/// frame, and the frames where playback switched.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub characters: Vec<FloorAlign>,
    pub simulation: Vec<Vec3>,
    pub switches: Vec<usize>,
}

/// `frames` frames of a character steered by `script` (frame number → what the
/// player asks), as a clip of the database's skeleton, and its trace.
pub fn steer(
    db: &MatchingDatabase,
    options: ControllerOptions,
    frames: usize,
    mut script: impl FnMut(usize) -> Steer,
) -> Result<(Clip, Trace), super::MotionError> {
    let sk = db.clips[0].skeleton();
    let n = sk.len();
    let mut ctl = Controller::new(db, options);
    let mut rot = vec![Quat::IDENTITY; frames * n];
    let mut tr = vec![Vec3::ZERO; frames * n];
    let mut trace = Trace::default();
    for f in 0..frames {
        let before = ctl.switches;
        ctl.step(
            db,
            &script(f),
            &mut rot[f * n..(f + 1) * n],
            &mut tr[f * n..(f + 1) * n],
        );
        if ctl.switches > before {
            trace.switches.push(f);
        }
        trace.characters.push(ctl.character);
        trace.simulation.push(ctl.simulation.position);
    }
    let clip = Clip::new(sk.clone(), db.frame_time, rot, tr)?;
    Ok((clip, trace))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The springs' closed forms are exact: one step of `t` equals any split of it,
    /// and a long wait reaches the goals.
    #[test]
    fn the_simulation_steps_exactly_and_reaches_its_goals() {
        let start = Simulation {
            position: Vec3::new(1.0, 0.0, -2.0),
            velocity: Vec3::new(0.5, 0.0, 0.3),
            acceleration: Vec3::new(-0.2, 0.0, 0.1),
            facing: 3.0,
            turning: -0.4,
        };
        let (goal_v, goal_f, h) = (Vec3::new(-1.2, 0.0, 0.7), -2.9, 0.27);
        let whole = start.after(goal_v, goal_f, h, 0.9);
        let mut split = start;
        for _ in 0..9 {
            split = split.after(goal_v, goal_f, h, 0.1);
        }
        assert!(whole.position.distance(split.position) < 1e-4);
        assert!(whole.velocity.distance(split.velocity) < 1e-4);
        assert!(angle_diff(whole.facing, split.facing).abs() < 1e-4);
        // The facing goes the short way round: 3.0 to -2.9 is +0.38 rad through π,
        // not -5.9.
        let still = Simulation {
            turning: 0.0,
            ..start
        };
        let soon = still.after(goal_v, goal_f, h, 0.1);
        let turned = angle_diff(soon.facing, still.facing);
        assert!(turned > 0.0 && turned < 0.39, "{turned}");
        let late = start.after(goal_v, goal_f, h, 20.0);
        assert!(late.velocity.distance(goal_v) < 1e-4);
        assert!(angle_diff(late.facing, goal_f).abs() < 1e-4);
        // Velocity integrates to position: the displacement over a short step is the
        // mean of the velocities at its ends times the step (to second order).
        let a = start.after(goal_v, goal_f, h, 1.0);
        let b = start.after(goal_v, goal_f, h, 1.001);
        let v = (b.position - a.position) / 0.001;
        assert!(v.distance((a.velocity + b.velocity) / 2.0) < 1e-2);
    }
}
