//! The evaluation protocol's steps as `posefield eval` runs them (one solver per clip, the
//! database retargeted onto the clip's own rig, the clip's root given, the state carried from
//! frame to frame), without Python: for profiling (callgrind counts the instructions of
//! `solver::step`, the same whatever the machine's load) and for the step times' median.
//!
//! cargo bench -p posefield-core --bench protocol -- DB.pfdb CLIPS... [--method apf] [--repeat N]
//!
//! CLIPS are BVH files, folders of them, or an eval report (`posefield eval ... --json F`), whose
//! `clip_files` are taken (the protocol's own draw: `--max-clips 60 --seed 1`).
//!
//! valgrind --tool=callgrind --collect-atstart=no \
//!   --toggle-collect='posefield_core::solver::step::step' target/release/deps/protocol-HASH DB F.json

use std::path::{Path, PathBuf};
use std::sync::Arc;

use posefield_core::character::Character;
use posefield_core::eval::{self, Asks};
use posefield_core::io::library::{find_clips, read_clip};
use posefield_core::solver::{Method, Solver, SolverSettings};

fn main() {
    let args = Args::parse();
    let db = Arc::new(posefield_core::archive::load(&args.database).expect("the database"));
    let mut times = Vec::new();
    for _ in 0..args.repeat {
        for clip in &args.clips {
            times.extend(track(&db, clip, args.method));
        }
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!(
        "{} clips, {} steps ({}): step_us median {:.2}, p99 {:.2}",
        args.clips.len(),
        times.len(),
        args.method.name(),
        at(0.5),
        at(0.99)
    );
}

/// The protocol on one clip; its step times, µs.
fn track(db: &Arc<posefield_core::PoseDatabase>, clip: &Path, method: Method) -> Vec<f64> {
    let file = find_clips(&[clip.to_path_buf()]).expect("a clip");
    let (motion, _) = read_clip(&file[0], &Default::default()).expect("a readable clip");
    let mut settings = SolverSettings::of(method);
    settings.rig.frame_time_s = motion.frame_time();
    settings.rig.floor_cm = eval::clip_floor(&motion) * motion.skeleton().cm_per_unit();
    let character = Character::new(motion.skeleton().clone()).expect("a character");
    let character = character.with_base_pose(&motion.pose(0)).expect("its pose");
    let mut solver = Solver::with_character(db.clone(), Arc::new(character), settings).unwrap();
    let label = clip.display().to_string();
    let track = eval::track_clip(&mut solver, &motion, &label, Asks::default()).unwrap();
    track.solved.step_us
}

struct Args {
    database: PathBuf,
    clips: Vec<PathBuf>,
    method: Method,
    repeat: usize,
}

impl Args {
    fn parse() -> Args {
        let mut rest = std::env::args().skip(1).filter(|a| a != "--bench");
        let mut args = Args {
            database: PathBuf::new(),
            clips: Vec::new(),
            method: Method::Apf,
            repeat: 1,
        };
        let mut positional = Vec::new();
        while let Some(a) = rest.next() {
            match a.as_str() {
                "--method" => args.method = Method::parse(&rest.next().unwrap()).unwrap(),
                "--repeat" => args.repeat = rest.next().unwrap().parse().unwrap(),
                _ => positional.push(PathBuf::from(a)),
            }
        }
        let (database, clips) = positional.split_first().expect("DB CLIPS...");
        args.database = database.clone();
        args.clips = clips.iter().flat_map(|c| clips_of(c)).collect();
        args
    }
}

/// A clip, a folder's clips, or an eval report's `clip_files`.
fn clips_of(path: &Path) -> Vec<PathBuf> {
    if path.extension().is_some_and(|e| e == "json") {
        let text = std::fs::read_to_string(path).expect("the report");
        let report: serde_json::Value = serde_json::from_str(&text).expect("JSON");
        let files = report["clip_files"].as_array().expect("clip_files");
        return files
            .iter()
            .map(|f| PathBuf::from(f.as_str().unwrap()))
            .collect();
    }
    find_clips(&[path.to_path_buf()])
        .expect("clips")
        .into_iter()
        .map(|c| c.path)
        .collect()
}
