//! `osteon`: the command line. It parses arguments, calls the core, and prints; the
//! animation math lives in the `osteon` crate. A library so that the Python module's
//! `python -m osteon` runs the very same command line.
//!
//! Exit codes: 0 success; 1 a file could not be read, was invalid, or the output could
//! not be written; 2 the command line itself was wrong (an unknown flag, a value out of
//! range, an output format the command does not write, a missing input).

mod commands;
mod dataset;
mod graph;
mod view;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "osteon",
    version,
    about = "Skeleton-based character animation: BVH, forward kinematics, interpolation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// How BVH files are read.
#[derive(clap::Args, Clone, Debug)]
pub struct ReadArgs {
    /// How position channels combine with a joint's OFFSET.
    #[arg(long, value_enum, default_value_t = Positions::Replace)]
    pub positions: Positions,
    /// Read what can be read: a truncated file's frames, duplicate names renamed.
    #[arg(long, conflicts_with = "strict")]
    pub lenient: bool,
    /// Every doubtful input is an error (more frame lines than declared, too).
    #[arg(long)]
    pub strict: bool,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Positions {
    /// Position channels replace the OFFSET (Blender, MotionBuilder, bvhio).
    Replace,
    /// OFFSET plus position channels (three.js, fairmotion).
    Add,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Format {
    Csv,
    Json,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GraphDistance {
    Windowed,
    Pose,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum RigMethod {
    /// Bone heat diffusion (Baran and Popovic 2007).
    Heat,
    /// Inverse distance to the bones.
    Distance,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum SkinMethod {
    /// Linear blend skinning.
    Lbs,
    /// Dual quaternion skinning.
    Dqs,
    /// Optimized centres of rotation (Le and Hodgins 2016): computed once from the
    /// weights, then the blended rotation about each vertex's centre.
    Cor,
    /// LBS corrected by Delta Mush (Mancewicz et al. 2014): smoothed, the rest mesh's
    /// detail put back in the smoothed surface's frames.
    DeltaMush,
    /// Direct Delta Mush (Le and Lewis 2019): delta mush's smoothing folded into
    /// per-vertex matrices computed once; each vertex the rigid fit of its smoothed
    /// neighbourhood.
    DirectDeltaMush,
}

impl From<SkinMethod> for osteon::skin::Method {
    fn from(m: SkinMethod) -> Self {
        match m {
            SkinMethod::Lbs => osteon::skin::Method::Lbs,
            SkinMethod::Dqs => osteon::skin::Method::Dqs,
            SkinMethod::Cor => osteon::skin::Method::Cor,
            SkinMethod::DeltaMush => osteon::skin::Method::DeltaMush,
            SkinMethod::DirectDeltaMush => osteon::skin::Method::DirectDeltaMush,
        }
    }
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum Example {
    /// The 4-joint robot arm of the lecture (arm, forearm, two gripper fingers).
    Robot,
    /// A 21-joint humanoid with a procedural walk cycle.
    Walker,
    /// A skinned cylinder twisted 180 degrees and bent 90 at its middle joint (glTF):
    /// where LBS and DQS differ.
    Twist,
    /// The cylinder bent 90 degrees through a skinned lattice of 2x6x2 cells (OBJ);
    /// --png: LBS (left) against the lattice (right).
    Lattice,
    /// The skinned cylinder with two blend shapes (bulge, taper) whose weights play
    /// with its bend (glTF): morph, then skin.
    Blendshapes,
    /// The cylinder bent 60 degrees by LBS with dynamic wrinkles across the inside of
    /// the bend (OBJ); --png: without (left) and with (right).
    Wrinkles,
    /// The walker's generated body rigged by bone heat, its left elbow bent 75
    /// degrees with wrinkles inside (OBJ); --png: the elbow without (left) and with
    /// (right).
    Elbow,
    /// The walker's generated body with muscles, its left arm curled 110 degrees
    /// (OBJ): the biceps keeps its volume and lifts the skin; --png: without (left)
    /// and with muscles (right, coloured by the rise).
    Curl,
    /// The skinned cylinder's upper bone swung 90 degrees and stopped, its upper half
    /// on springs (OBJ: the frame where it lags most); --png: the top ring's lag over
    /// time at 24, 60 and 240 frames a second.
    Jiggle,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkMethod {
    Fabrik,
    Ccd,
    /// Damped least squares.
    Dls,
    /// Analytic, for a chain of two bones.
    TwoBone,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkLimits {
    Dof,
    Clip,
    None,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewMethod {
    /// Linear blend skinning.
    Lbs,
    /// Dual quaternion skinning.
    Dqs,
    /// Optimized centres of rotation.
    Cor,
    /// LBS corrected by delta mush (computed by the core on the CPU, frame by frame).
    DeltaMush,
    /// Direct delta mush (computed by the core on the CPU, frame by frame).
    DirectDeltaMush,
    /// LBS and DQS, side by side.
    Side,
}

#[derive(clap::Args, Clone, Debug)]
pub struct ServeArgs {
    /// Port on 127.0.0.1 (default: a free one).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// Do not open a browser.
    #[arg(long)]
    pub no_open: bool,
    /// The largest file the page may upload, in MiB.
    #[arg(long, default_value_t = 256)]
    pub max_upload_mib: usize,
}

#[derive(Subcommand)]
enum Command {
    /// BVH: the joint tree with channels, frames, frame rate, duration, motion bounds and
    /// warnings. glTF: its skins, meshes and animations.
    Info {
        file: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// World positions of every joint (end sites included) at a frame or a time, of a
    /// BVH clip or of a glTF file's animation.
    Fk {
        file: PathBuf,
        /// With a glTF file: the animation, by name or index (default: the first).
        #[arg(long)]
        clip: Option<String>,
        /// Frame index, from 0 (the default is frame 0).
        #[arg(long, conflicts_with = "time")]
        frame: Option<usize>,
        /// Time in seconds, interpolated between frames.
        #[arg(long)]
        time: Option<f64>,
        #[arg(long, value_enum, default_value_t = Format::Csv)]
        format: Format,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Convert between BVH and glTF (.glb, .gltf); resample, trim or scale on the way.
    /// `convert IN OUT`, or `convert INPUTS... --out-dir DIR --to EXT` for many files
    /// (folders, patterns) at once on all cores.
    Convert {
        /// IN OUT; with --out-dir, the inputs (files, folders, patterns).
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Convert every input into this folder (DIR/NAME.EXT; names made unique).
        #[arg(long, requires = "to", conflicts_with = "mesh")]
        out_dir: Option<PathBuf>,
        /// With --out-dir: the output format, bvh, glb or gltf.
        #[arg(long, requires = "out_dir")]
        to: Option<String>,
        /// With a glTF output: a mesh (OBJ or glTF) in the skeleton's rest pose, skinned
        /// to it with weights by distance to the bones.
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// Influences per vertex for --mesh.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(1..=8))]
        influences: u8,
        /// With a glTF input: the animation, by name or index (default: the first).
        #[arg(long)]
        clip: Option<String>,
        /// New frame rate; frames are sampled by slerp.
        #[arg(long)]
        fps: Option<f64>,
        /// Start time in seconds.
        #[arg(long)]
        start: Option<f64>,
        /// End time in seconds.
        #[arg(long)]
        end: Option<f64>,
        /// Multiply every offset and translation (units: 0.01 turns cm into m).
        #[arg(long)]
        scale: Option<f32>,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Deform a rigged glTF character at a time of one of its clips and write OBJ
    /// (-o x.obj), or with --frames every frame into a folder (-o DIR gets
    /// DIR/frame_0000.obj, frame_0001.obj, ...).
    Skin {
        file: PathBuf,
        /// The animation, by name or index (default: the first; none: the bind pose).
        #[arg(long)]
        clip: Option<String>,
        /// Time in seconds within the clip.
        #[arg(long, default_value_t = 0.0, conflicts_with = "frames")]
        time: f64,
        /// Every frame of the clip, one OBJ each, into the folder given by -o.
        #[arg(long)]
        frames: bool,
        #[arg(long, value_enum, default_value_t = SkinMethod::Lbs)]
        method: SkinMethod,
        /// Skinning + free-form deformation: a lattice of LxMxN cells around the mesh
        /// (its control points skinned by LBS, weights by distance to the bones), the
        /// mesh following the lattice (e.g. 2x6x2).
        #[arg(long, conflicts_with = "method")]
        ffd: Option<String>,
        /// Dynamic wrinkles: `auto` (across the inside of every elbow and knee, by
        /// name, that bends in the clip) or a JSON file ({"wrinkles": [{"joint":
        /// "LeftForeArm", "waves": 3}, {"path": [vertices], "radius": r}]}).
        #[arg(long, conflicts_with = "ffd")]
        wrinkles: Option<String>,
        /// Output OBJ file (.obj), or with --frames the folder of one OBJ a frame.
        #[arg(short, long)]
        output: PathBuf,
    },
    /// A glTF scene's animation as a mesh sequence: a PC2 point cache (-o OUT.pc2:
    /// start frame 0, sample rate 1, sample k at time k / fps), a glTF morph-target
    /// animation (-o OUT.glb: a target a frame) or a folder of OBJ files (-o DIR:
    /// frame_0000.obj, ...), every mesh as skin writes them.
    Bake {
        file: PathBuf,
        /// The animation, by name or index (default: the first).
        #[arg(long)]
        clip: Option<String>,
        /// Samples a second (default: the clip's own rate).
        #[arg(long)]
        fps: Option<f64>,
        #[arg(long, value_enum, default_value_t = SkinMethod::Lbs)]
        method: SkinMethod,
        #[arg(short, long)]
        output: PathBuf,
    },
    /// Fit a skinned rig to a mesh sequence (smooth skinning decomposition with rigid
    /// bones, Le and Deng 2012): bones, their motion and sparse weights, as glTF.
    FitRig {
        /// The sequence: a PC2 point cache (.pc2), a folder of OBJ files, or a glTF
        /// animation (.glb, .gltf; a skinned character reads as its bake).
        sequence: PathBuf,
        /// Bones to find.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        bones: u16,
        /// The mesh at rest (OBJ, or a glTF scene in its rest pose): its triangles,
        /// and its points as the bind pose. Default: the sequence's first frame (a PC2
        /// file, which has no triangles, needs it).
        #[arg(long)]
        rest: Option<PathBuf>,
        /// Most bones a vertex follows.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(1..=8))]
        influences: u8,
        /// Rounds of weights then transforms after the initial clustering.
        #[arg(long, default_value_t = 30)]
        iterations: usize,
        /// The glTF input's animation, by name or index (default: the first).
        #[arg(long)]
        clip: Option<String>,
        /// Frames a second of the sequence (default: a glTF's own rate, else 30).
        #[arg(long)]
        fps: Option<f64>,
        /// A picture: the rest mesh coloured by each vertex's main bone (left), and the
        /// rig's middle frame coloured by its distance to the sequence (right; red at
        /// 0.5 % of the diagonal).
        #[arg(long)]
        png: Option<PathBuf>,
        /// Output glTF (.glb or .gltf).
        #[arg(short, long)]
        output: PathBuf,
    },
    /// The skeleton of a bare mesh (OBJ, or a glTF file's meshes all together at rest
    /// in world space): its curve skeleton by mesh contraction, and the humanoid
    /// template (Hips, Spine, Chest, Neck, Head, arms, legs) fitted into it when the
    /// shape is one. Writes BVH in the mesh's rest pose.
    Skeleton {
        mesh: PathBuf,
        /// The skeleton (BVH).
        #[arg(short, long)]
        output: PathBuf,
        /// Also write the curve skeleton as OBJ lines.
        #[arg(long)]
        curve: Option<PathBuf>,
        /// The mesh's up axis: x, y, z, -x, -y or -z.
        #[arg(long, default_value = "y")]
        up: String,
        /// The way the character faces.
        #[arg(long, default_value = "z")]
        front: String,
        /// Write the curve skeleton's joints even when a humanoid fits.
        #[arg(long)]
        plain: bool,
        /// A picture: the mesh from the front (left), the curve skeleton (blue) and
        /// the skeleton written (red) over its outline (right).
        #[arg(long)]
        png: Option<PathBuf>,
    },
    /// Rig a mesh to a skeleton (weights by bone heat or distance) and write glTF.
    Rig {
        /// The mesh (OBJ or glTF) and the skeleton (BVH or glTF), in the same pose; with
        /// --body, only the skeleton; with --auto-skeleton, only the mesh.
        #[arg(required = true, num_args = 1..=2)]
        inputs: Vec<PathBuf>,
        /// Generate the mesh: a body around the skeleton.
        #[arg(long)]
        body: bool,
        /// Find the skeleton in the mesh (as `osteon skeleton` does); clips given with
        /// --clip are retargeted onto it by joint names.
        #[arg(long, conflicts_with = "body")]
        auto_skeleton: bool,
        /// With --auto-skeleton: the mesh's up axis.
        #[arg(long, default_value = "y")]
        up: String,
        /// With --auto-skeleton: the way the character faces.
        #[arg(long, default_value = "z")]
        front: String,
        #[arg(long, value_enum, default_value_t = RigMethod::Heat)]
        method: RigMethod,
        /// Influences per vertex.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(1..=8))]
        influences: u8,
        /// Another clip of the same skeleton to carry into the output (BVH); with
        /// --auto-skeleton, a clip of any skeleton, retargeted by joint names.
        #[arg(long)]
        clip: Vec<PathBuf>,
        /// Multiply the skeleton (and its clips) by this, before anything else.
        #[arg(long)]
        scale: Option<f32>,
        /// Scale and move the skeleton into the mesh's box.
        #[arg(long)]
        fit: bool,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// A closed body mesh around a skeleton's rest pose (capsules blended, OBJ out).
    Body {
        /// A BVH, or a glTF file (its first skin).
        skeleton: PathBuf,
        /// Grid cells along the body's longest side.
        #[arg(long, default_value_t = 96)]
        resolution: usize,
        /// Multiplies every bone's radius.
        #[arg(long, default_value_t = 1.0)]
        thickness: f32,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Place muscles that keep their volume on a humanoid (biceps, triceps, forearm,
    /// deltoid, pectoral, glute, quadriceps, hamstrings, calf a side, by joint names)
    /// and write them as JSON to edit: a glTF character's first skinned mesh, or a
    /// BVH skeleton in a generated body weighted by bone heat.
    Muscles {
        character: PathBuf,
        /// The character's facing axis (+Z by osteon's convention).
        #[arg(long, default_value = "z")]
        front: String,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Read each file (BVH, glTF, OBJ; on all cores) and print every problem with its
    /// line and column on stderr; `FILE: ok` and the count of invalid files on stdout.
    Validate {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// A corpus of BVH and glTF files (folders, patterns, files) to training arrays:
    /// a Zarr store of one group per skeleton (rotations as quaternions, 6D,
    /// axis-angle or matrices, world and root-relative positions, velocities, root
    /// trajectory, foot contacts, statistics, windows) and a Parquet manifest with a
    /// row per clip and per failure (file, line, column). Run again on the same output,
    /// files already stored (by content hash) are skipped.
    Dataset {
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The store (a folder, e.g. corpus.zarr).
        #[arg(short, long)]
        output: PathBuf,
        /// Resample every clip to this frame rate (from its own frame time).
        #[arg(long)]
        fps: Option<f64>,
        /// Comma-separated: quaternions, rot6d, axis_angle, matrices, positions_world,
        /// positions_local (or positions for both), velocities, root, contacts, all
        /// (default: all but axis_angle and matrices).
        #[arg(long)]
        features: Option<String>,
        /// Windows of this many frames within clips (start frames in `windows`).
        #[arg(long)]
        window: Option<usize>,
        /// Frames between window starts (default: the window, no overlap).
        #[arg(long, requires = "window")]
        stride: Option<usize>,
        /// Multiply positions and offsets (0.01: centimetres to metres).
        #[arg(long, conflicts_with = "units")]
        scale: Option<f64>,
        /// The files' units, to metres: m, dm, cm, mm, in, ft, cmu (the CMU database's
        /// 1/0.45 inch), or auto (chosen from each skeleton's rest height; recorded in
        /// the manifest).
        #[arg(long)]
        units: Option<String>,
        /// Frames a chunk of the store's arrays.
        #[arg(long, default_value_t = 4096)]
        chunk_frames: usize,
        /// threads (this process, all cores), processes (a local Dask cluster), or the
        /// address of a Dask scheduler (tcp://host:8786); the last two need the Python
        /// module with distributed (OSTEON_PYTHON names the interpreter).
        #[arg(long, default_value = "threads")]
        scheduler: String,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Show files in the browser: skeleton, skinned mesh, clips, joints. Serves on
    /// 127.0.0.1 until Ctrl-C.
    View {
        /// BVH, glTF/GLB, or OBJ (rigged to --skeleton) files, or mesh sequences (a
        /// folder of OBJ files, a PC2 point cache), side by side.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// The skeleton (BVH or glTF) an OBJ mesh is rigged to.
        #[arg(long)]
        skeleton: Option<PathBuf>,
        /// The mesh (OBJ or glTF) a PC2 point cache moves; by default X.obj beside
        /// X.pc2.
        #[arg(long)]
        rest: Option<PathBuf>,
        /// Frames a second of a mesh sequence (PC2 and OBJ files say none).
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// How an OBJ mesh is weighted to --skeleton.
        #[arg(long, value_enum, default_value_t = RigMethod::Heat)]
        weights: RigMethod,
        /// Render one frame with headless Chromium into this PNG, then exit.
        #[arg(long)]
        screenshot: Option<PathBuf>,
        /// Time of the screenshot, in seconds.
        #[arg(long, default_value_t = 0.0, requires = "screenshot")]
        time: f64,
        /// Size of the screenshot, WIDTHxHEIGHT.
        #[arg(long, default_value = "1280x720", requires = "screenshot")]
        size: String,
        /// Skinning shown first.
        #[arg(long, value_enum, default_value_t = ViewMethod::Lbs)]
        method: ViewMethod,
        /// The BVH files (walks, runs, turns of one rig) make one character steered
        /// by motion matching: WASD to walk, Shift to run.
        #[arg(long)]
        steer: bool,
        #[command(flatten)]
        serve: ServeArgs,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// The built-in walker in a generated body rigged by bone heat: writes demo.glb
    /// (and demo.png when Chromium is installed), then shows it until Ctrl-C.
    Demo {
        /// Folder for demo.glb and demo.png.
        #[arg(long, default_value = ".")]
        dir: PathBuf,
        /// Write the files and exit without serving.
        #[arg(long)]
        no_serve: bool,
        #[command(flatten)]
        serve: ServeArgs,
    },
    /// Pose a frame (or every frame) by inverse kinematics: each --target joint put at
    /// its point, the chain above it turned (bone lengths kept), BVH out.
    Ik {
        input: PathBuf,
        /// JOINT=X,Y,Z in the file's model space; repeat for several.
        #[arg(long = "target", required = true)]
        targets: Vec<String>,
        /// The frame to pose (the default is frame 0).
        #[arg(long, default_value_t = 0, conflicts_with = "all_frames")]
        frame: usize,
        /// Every frame: the joints held on their targets through the clip (a hand on a
        /// table).
        #[arg(long)]
        all_frames: bool,
        #[arg(long, value_enum, default_value_t = IkMethod::Fabrik)]
        method: IkMethod,
        /// The chain's first joint for each target, JOINT=ROOT (default: from just below
        /// the nearest branching ancestor; several targets with fabrik or dls are solved
        /// together, from the lowest joint above them all).
        #[arg(long = "root")]
        roots: Vec<String>,
        /// JOINT=X,Y,Z,W: the model rotation (a unit quaternion) the joint of a --target
        /// must also take (fabrik or dls; reached by damped least squares).
        #[arg(long = "orientation")]
        orientations: Vec<String>,
        /// The skeleton's root may translate when the rotations alone cannot reach the
        /// targets (a body pulled by its hands); the chains then start at the root.
        #[arg(long)]
        translate_root: bool,
        /// Joint limits: the skeleton's degrees of freedom (one-channel joints are
        /// hinges, so that the BVH can hold the result), the ranges the clip uses, or none.
        #[arg(long, value_enum, default_value_t = IkLimits::Dof)]
        limits: IkLimits,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Feet that stay planted: contacts found from height and speed, each foot pinned
    /// where it landed by two-bone IK on its leg; prints the sliding before and after.
    Footlock {
        input: PathBuf,
        /// The foot joints, A,B (default: found by name, else by shape).
        #[arg(long, value_delimiter = ',')]
        joints: Vec<String>,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// A motion graph (Kovar et al. 2002): the clips cut where two stretches of
    /// motion are close (windowed point-cloud distance after the best floor
    /// alignment), connected, pruned to the largest strongly connected component.
    Graph {
        /// BVH files of one rig (joint names and parents agree; any order).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// The frame rate the clips are resampled to.
        #[arg(long, default_value_t = 30.0)]
        fps: f64,
        /// The window in frames: the length of a transition's blend.
        #[arg(long, default_value_t = 10)]
        window: usize,
        /// The largest distance of a transition (root mean square, file units);
        /// default: the median of the local minima, printed.
        #[arg(long)]
        threshold: Option<f32>,
        /// What the matrix measures: Kovar's windowed point-cloud distance after the
        /// best floor alignment, or the core's plain pose distance (for comparison).
        #[arg(long, value_enum, default_value_t = GraphDistance::Windowed)]
        distance: GraphDistance,
        /// Also the distance matrix as a picture (PNG, at most 1024 pixels a side),
        /// transitions in red.
        #[arg(long)]
        matrix: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// New motion from a motion graph: a random walk, transitions blended.
    Synth {
        /// A graph written by `osteon graph` (its source files are read again).
        graph: PathBuf,
        /// Length of a random walk; with --path, the longest the walk may last.
        #[arg(long, required_unless_present = "path")]
        seconds: Option<f64>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Follow this path on the floor instead of walking at random: a CSV file of
        /// x,z points (the clips' units; a header line is allowed), by branch and bound
        /// over the graph.
        #[arg(long)]
        path: Option<PathBuf>,
        /// Keep the feet planted through the blends (footlock; the legs of the window
        /// after each blend change too).
        #[arg(long)]
        plant_feet: bool,
        /// A JSON report: the stretches of the sources played and the transitions.
        #[arg(long)]
        report: Option<PathBuf>,
        #[arg(short, long)]
        output: PathBuf,
        #[command(flatten)]
        read: ReadArgs,
    },
    /// Write a built-in clip made by code.
    Example {
        #[arg(value_enum)]
        name: Example,
        output: PathBuf,
        /// With twist: also a picture of the cylinder twisted 180 degrees, LBS (left)
        /// against DQS (right), drawn in software (no browser needed).
        #[arg(long)]
        png: Option<PathBuf>,
    },
}

/// Runs the command line on `args` (the program name first) and returns the exit code.
pub fn run<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return e.exit_code() as u8;
        }
    };
    let result = match cli.command {
        Command::Info { file, read } => commands::info(&file, &read),
        Command::Fk {
            file,
            clip,
            frame,
            time,
            format,
            read,
        } => commands::fk(&file, clip.as_deref(), frame, time, format, &read),
        Command::Convert {
            paths,
            out_dir,
            to,
            mesh,
            influences,
            clip,
            fps,
            start,
            end,
            scale,
            read,
        } => {
            let args = |input, output| commands::ConvertArgs {
                input,
                output,
                mesh: mesh.as_deref(),
                influences: influences as usize,
                clip: clip.as_deref(),
                fps,
                start,
                end,
                scale,
            };
            match (&out_dir, &paths[..]) {
                (Some(dir), _) => {
                    let each = args(std::path::Path::new(""), std::path::Path::new(""));
                    commands::convert_many(&paths, dir, to.as_deref().unwrap_or(""), &each, &read)
                }
                (None, [input, output]) => commands::convert(&args(input, output), &read),
                (None, _) => commands::usage(format!(
                    "convert takes IN OUT, or INPUTS... --out-dir DIR --to EXT ({} paths given)",
                    paths.len()
                )),
            }
        }
        Command::Skin {
            file,
            clip,
            time,
            frames,
            method,
            ffd,
            wrinkles,
            output,
        } => commands::skin(
            &file,
            clip.as_deref(),
            time,
            frames,
            method,
            ffd.as_deref(),
            wrinkles.as_deref(),
            &output,
        ),
        Command::Bake {
            file,
            clip,
            fps,
            method,
            output,
        } => commands::bake(&file, clip.as_deref(), fps, method, &output),
        Command::FitRig {
            sequence,
            bones,
            rest,
            influences,
            iterations,
            clip,
            fps,
            png,
            output,
        } => commands::fit_rig(&commands::FitRigArgs {
            sequence: &sequence,
            bones: bones as usize,
            rest: rest.as_deref(),
            influences: influences as usize,
            iterations,
            clip: clip.as_deref(),
            fps,
            png: png.as_deref(),
            output: &output,
        }),
        Command::Validate { files, read } => commands::validate(&files, &read),
        Command::Skeleton {
            mesh,
            output,
            curve,
            up,
            front,
            plain,
            png,
        } => commands::skeleton(
            &mesh,
            &output,
            curve.as_deref(),
            (&up, &front),
            plain,
            png.as_deref(),
        ),
        Command::Rig {
            inputs,
            body,
            auto_skeleton,
            up,
            front,
            method,
            influences,
            clip,
            scale,
            fit,
            output,
            read,
        } => commands::rig(
            &commands::RigArgs {
                inputs: &inputs,
                body,
                auto_skeleton: auto_skeleton.then_some((up.as_str(), front.as_str())),
                method,
                influences: influences as usize,
                clips: &clip,
                scale,
                fit,
                output: &output,
            },
            &read,
        ),
        Command::Muscles {
            character,
            front,
            output,
            read,
        } => commands::muscles(&character, &front, &output, &read),
        Command::Body {
            skeleton,
            resolution,
            thickness,
            output,
            read,
        } => commands::body(&skeleton, resolution, thickness, &output, &read),
        Command::Ik {
            input,
            targets,
            frame,
            all_frames,
            method,
            roots,
            orientations,
            translate_root,
            limits,
            output,
            read,
        } => commands::ik(
            &commands::IkArgs {
                input: &input,
                targets: &targets,
                frame,
                all_frames,
                method,
                roots: &roots,
                orientations: &orientations,
                translate_root,
                limits,
                output: &output,
            },
            &read,
        ),
        Command::Footlock {
            input,
            joints,
            output,
            read,
        } => commands::footlock(&input, &joints, &output, &read),
        Command::Graph {
            inputs,
            fps,
            window,
            threshold,
            distance,
            matrix,
            output,
            read,
        } => graph::graph(
            &graph::GraphArgs {
                inputs: &inputs,
                fps,
                window,
                threshold,
                metric: match distance {
                    GraphDistance::Windowed => osteon::motion::distance::Metric::Windowed,
                    GraphDistance::Pose => osteon::motion::distance::Metric::Pose,
                },
                output: &output,
                matrix: matrix.as_deref(),
            },
            &read,
        ),
        Command::Synth {
            graph: graph_file,
            seconds,
            seed,
            path,
            plant_feet,
            report,
            output,
            read,
        } => graph::synth(
            &graph::SynthArgs {
                graph: &graph_file,
                seconds,
                seed,
                path: path.as_deref(),
                plant_feet,
                output: &output,
                report: report.as_deref(),
            },
            &read,
        ),
        Command::Dataset {
            inputs,
            output,
            fps,
            features,
            window,
            stride,
            scale,
            units,
            chunk_frames,
            scheduler,
            quiet,
            read,
        } => dataset::dataset(
            &dataset::DatasetArgs {
                inputs: &inputs,
                output: &output,
                fps,
                features: features.as_deref(),
                window,
                stride,
                scale,
                units: units.as_deref(),
                chunk_frames,
                scheduler: &scheduler,
                quiet,
            },
            &read,
        ),
        Command::Example { name, output, png } => commands::example(name, &output, png.as_deref()),
        Command::View {
            files,
            skeleton,
            rest,
            fps,
            weights,
            screenshot,
            time,
            size,
            method,
            steer,
            serve,
            read,
        } => view::view(
            &view::ViewArgs {
                files: &files,
                skeleton,
                rest,
                fps,
                weights,
                screenshot: screenshot.as_deref(),
                time,
                size: &size,
                method,
                steer,
                serve: &serve,
            },
            &read,
        ),
        Command::Demo {
            dir,
            no_serve,
            serve,
        } => view::demo(&dir, no_serve, &serve),
    };
    match result {
        Ok(code) => code,
        Err(e)
            if e.downcast_ref::<std::io::Error>()
                .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) =>
        {
            // The reader of our output (`| head`) has gone: not an error of ours.
            0
        }
        Err(e) => {
            eprintln!("osteon: error: {e}");
            if e.downcast_ref::<commands::Usage>().is_some() {
                2
            } else {
                1
            }
        }
    }
}
