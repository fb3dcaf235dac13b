//! A crowd: many characters on one database, stepped together.
//!
//! A batch is one [`Rig`] (the database retargeted onto the character, the chains, the neutral
//! pose: everything a character only reads) and one [`State`] and settings per character. A
//! step hands each character its targets (and root) and splits the characters between threads,
//! each lending its own scratch; since no character reads another's state, a batch steps every
//! character exactly as a lone [`Solver`](super::Solver) would, bit for bit, whatever the number
//! of threads.
//!
//! ```
//! # use std::sync::Arc;
//! # use glam::DVec3;
//! # use posefield_core::{io::bvh, offline::{Builder, BuildSettings, SourceClip}};
//! # use posefield_core::solver::{SolverBatch, SolverSettings};
//! # let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/arm_yup_cm.bvh");
//! # let motion = bvh::read(path, &Default::default()).unwrap();
//! # let mut builder = Builder::new(BuildSettings::default(), motion.skeleton()).unwrap();
//! # builder.add(0, &motion, SourceClip::of("a.bvh", "00".repeat(32), &motion)).unwrap();
//! let db = Arc::new(builder.finish().unwrap());
//! let character = Arc::new(db.character().clone());
//! let mut crowd = SolverBatch::new(db, character, SolverSettings::default(), 3, Some(2)).unwrap();
//! let hand = crowd.roots()[0].point(DVec3::ZERO);
//! let targets: Vec<DVec3> = (0..3).map(|k| hand + DVec3::new(k as f64, 30.0, 20.0)).collect();
//! crowd.step(&targets, None).unwrap();
//! assert_eq!(crowd.residuals_cm().len(), 3);
//! ```

use std::cell::Cell;
use std::sync::Arc;

use glam::{DQuat, DVec3};
use rayon::prelude::*;

use super::rig::Rig;
use super::state::State;
use super::step::{self, Scratch};
use super::{check_vector, checked_transform, look_at, Aims, RootInput, Solution, SolverSettings};
use crate::character::Character;
use crate::database::PoseDatabase;
use crate::error::{list_choices, Error, Result};
use crate::pose::{transforms_into, Pose, Space, Transform};
use crate::settings::Settings;

/// Most characters one batch holds (about 4 KB of state each).
pub const MAX_CHARACTERS: usize = 1_000_000;

/// Most threads a batch's own pool may have.
pub const MAX_THREADS: usize = 1024;

/// Characters given to one thread at a time: a step is microseconds, a task switch a fraction of
/// one, so chunks of this many keep rayon's overhead small while still balancing the threads.
const MIN_CHUNK: usize = 16;

/// The settings every character of a rig shares: they decide the rig ([`Rig`]): its field data
/// (`effector`, `effectors`, `full_body`, `limit_margin_deg`), its chains' weights, its default
/// root on the floor, the lags of the target history, the gaze.
pub const SHARED_SETTINGS: [&str; 11] = [
    "effector",
    "effectors",
    "effector_weights",
    "full_body",
    "clavicle_weight",
    "spine_ik_weight",
    "floor_cm",
    "frame_time_s",
    "limit_margin_deg",
    "look_at_joint",
    "look_at_axis",
];

/// Many characters on one rig, each with its own state and settings, stepped together on a
/// thread pool.
pub struct SolverBatch {
    rig: Arc<Rig>,
    /// Each character's settings (shared until one is given its own) and state.
    settings: Vec<Arc<SolverSettings>>,
    states: Vec<State>,
    solutions: Vec<Solution>,
    /// The batch's own threads; `None`: rayon's global pool.
    pool: Option<rayon::ThreadPool>,
}

impl SolverBatch {
    /// `count` characters animating `character` on `db`, each at the neutral pose and the default
    /// root; the rig is derived once and shared. `threads`: a pool of this many threads of the
    /// batch's own (`None`: rayon's global pool, one thread per core).
    pub fn new(
        db: Arc<PoseDatabase>,
        character: Arc<Character>,
        settings: SolverSettings,
        count: usize,
        threads: Option<usize>,
    ) -> Result<SolverBatch> {
        if !(1..=MAX_CHARACTERS).contains(&count) {
            return Err(Error::invalid(format!(
                "a batch holds 1 to {MAX_CHARACTERS} characters, {count} asked for"
            )));
        }
        let pool = threads.map(thread_pool).transpose()?;
        let rig = Arc::new(Rig::new(db, character, &settings)?);
        let state = State::new(&rig);
        let settings = Arc::new(settings);
        Ok(SolverBatch {
            settings: vec![settings; count],
            states: vec![state; count],
            solutions: vec![Solution::default(); count],
            rig,
            pool,
        })
    }

    /// The rig every character steps on.
    pub fn rig(&self) -> &Arc<Rig> {
        &self.rig
    }

    /// How many characters.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Never true: a batch holds at least one character.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The character every state animates.
    pub fn character(&self) -> &Arc<Character> {
        self.rig.character()
    }

    /// Effectors per character: each step takes this many targets per character.
    pub fn effectors(&self) -> usize {
        self.rig.effectors().len()
    }

    /// Threads a step runs on.
    pub fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map_or_else(rayon::current_num_threads, |p| p.current_num_threads())
    }

    /// What each character's last step did (default before any step, and after a reset).
    pub fn solutions(&self) -> &[Solution] {
        &self.solutions
    }

    /// One time step of every character: `targets` holds each character's targets in turn
    /// (`len() × effectors()`, world, rig units); `roots`, when given, each character's
    /// `world_from_root` (else each root stays where it is, as [`Solver::step`](super::Solver::step) with `None`).
    /// Every input is checked before any character moves: an error changes nothing.
    pub fn step(&mut self, targets: &[DVec3], roots: Option<&[Transform]>) -> Result<()> {
        self.step_aimed(targets, &[], roots)
    }

    /// [`SolverBatch::step`], each character meeting its own [`Aims`] too (effector
    /// orientations, a point to look at): `aims` holds one per character, or none.
    pub fn step_aimed(
        &mut self,
        targets: &[DVec3],
        aims: &[Aims],
        roots: Option<&[Transform]>,
    ) -> Result<()> {
        self.check_inputs(targets, roots)?;
        self.check_aims(aims)?;
        let none = Aims::default();
        let e = self.effectors();
        let rig = &self.rig;
        let work = self
            .states
            .par_iter_mut()
            .zip(self.settings.par_iter())
            .zip(self.solutions.par_iter_mut())
            .zip(targets.par_chunks(e))
            .enumerate()
            .with_min_len(MIN_CHUNK);
        let step = |(k, (((state, settings), solution), targets)): StepItem<'_>| -> Result<()> {
            let root = roots.map_or(RootInput::Keep, |r| RootInput::Given(r[k]));
            let aims = aims.get(k).unwrap_or(&none);
            *solution = step_on_lent_scratch(rig, settings, state, targets, aims, root)
                .map_err(|err| Error::invalid(format!("character {k}: {err}")))?;
            Ok(())
        };
        on(self.pool.as_ref(), || work.try_for_each(step))
    }

    /// The checks [`Solver::step`](super::Solver::step) makes, for every character, before any of them moves.
    fn check_inputs(&self, targets: &[DVec3], roots: Option<&[Transform]>) -> Result<()> {
        let (n, e) = (self.len(), self.effectors());
        if targets.len() != n * e {
            return Err(Error::invalid(format!(
                "{} targets given for {n} characters of {e} effector(s): {} expected",
                targets.len(),
                n * e
            )));
        }
        if let Some((k, err)) = first_error(targets, |t| check_vector(*t, "target")) {
            return Err(Error::invalid(format!("character {}: {err}", k / e)));
        }
        let Some(roots) = roots else {
            return Ok(());
        };
        if roots.len() != n {
            return Err(Error::invalid(format!(
                "{} roots given for {n} characters",
                roots.len()
            )));
        }
        match first_error(roots, |r| checked_transform(*r, "root").map(|_| ())) {
            Some((k, err)) => Err(Error::invalid(format!("character {k}: {err}"))),
            None => Ok(()),
        }
    }

    /// The checks [`Solver::step_aimed`](super::Solver::step_aimed) makes of the aims, for every character (a look-at
    /// point at a character's head included).
    fn check_aims(&self, aims: &[Aims]) -> Result<()> {
        let (n, e) = (self.len(), self.effectors());
        if !aims.is_empty() && aims.len() != n {
            return Err(Error::invalid(format!(
                "{} aims given for {n} characters: give one per character, or none",
                aims.len()
            )));
        }
        for (k, (state, a)) in self.states.iter().zip(aims).enumerate() {
            let looks = |p| look_at::error_deg(&self.rig, state, p).map(|_| ());
            a.check(e)
                .and_then(|()| a.look_at.map_or(Ok(()), looks))
                .map_err(|err| Error::invalid(format!("character {k}: {err}")))?;
        }
        Ok(())
    }

    /// Every character (`None`) or one back to the neutral pose and the default root.
    pub fn reset(&mut self, index: Option<usize>) -> Result<()> {
        let range = match index {
            Some(k) => self.checked(k)?..k + 1,
            None => 0..self.len(),
        };
        for k in range {
            self.states[k].reset(&self.rig);
            self.solutions[k] = Solution::default();
        }
        Ok(())
    }

    /// Character `index`'s settings.
    pub fn settings(&self, index: usize) -> Result<&SolverSettings> {
        Ok(&self.settings[self.checked(index)?])
    }

    /// New settings for character `index`, its state kept: any setting but the
    /// [`SHARED_SETTINGS`], which must stay as the batch was made with.
    pub fn set_settings(&mut self, index: usize, settings: SolverSettings) -> Result<()> {
        let k = self.checked(index)?;
        settings.validate()?;
        check_shared(self.rig.settings(), &settings)?;
        self.settings[k] = Arc::new(settings);
        Ok(())
    }

    /// Character `index`'s settings with `given` (a JSON object of setting names to values)
    /// merged in, as [`SolverBatch::set_settings`] takes them.
    pub fn with_settings(
        &self,
        index: usize,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<SolverSettings> {
        SolverSettings::merged_onto(self.settings(index)?, given)
    }

    fn checked(&self, index: usize) -> Result<usize> {
        if index < self.len() {
            return Ok(index);
        }
        Err(Error::invalid(format!(
            "character {index} out of range: the batch holds {} (0 to {})",
            self.len(),
            self.len() - 1
        )))
    }

    /// Every character's root (`world_from_root`) now.
    pub fn roots(&self) -> Vec<Transform> {
        self.states.iter().map(State::world_from_root).collect()
    }

    /// Every character's effector distances to their targets after the last step, cm
    /// (`len() × effectors()`).
    pub fn residuals_cm(&self) -> Vec<f64> {
        self.states
            .iter()
            .flat_map(|s| s.residuals_cm.iter().copied())
            .collect()
    }

    /// Character `index`'s pose of the whole rig, as [`Solver::pose`](super::Solver::pose) gives
    /// it.
    pub fn pose(&self, index: usize) -> Result<Pose> {
        Ok(self.states[self.checked(index)?].pose(&self.rig))
    }

    /// Every character's pose of the whole rig as [`Solver::pose`](super::Solver::pose) gives it: local rotations into
    /// `rotations` and translations into `translations` (each `len() × rig joints`).
    pub fn poses_into(&self, rotations: &mut [DQuat], translations: &mut [DVec3]) -> Result<()> {
        let joints = self.joints();
        self.check_out(rotations.len(), "rotations")?;
        self.check_out(translations.len(), "translations")?;
        let rig = &self.rig;
        let work = self
            .states
            .par_iter()
            .zip(rotations.par_chunks_mut(joints))
            .zip(translations.par_chunks_mut(joints))
            .with_min_len(MIN_CHUNK);
        on(self.pool.as_ref(), || {
            work.for_each(|((state, r), t)| {
                let pose = state.pose(rig);
                r.copy_from_slice(&pose.rotations);
                t.copy_from_slice(&pose.translations);
            })
        });
        Ok(())
    }

    /// Every character's joint transforms of the whole rig in `space` (as
    /// [`Pose::transforms`](crate::pose::Pose::transforms) of [`Solver::pose`](super::Solver::pose)), `len() × rig
    /// joints`, into `out`.
    pub fn transforms_into(&self, space: Space, out: &mut [Transform]) -> Result<()> {
        let joints = self.joints();
        self.check_out(out.len(), "transforms")?;
        let (rig, skeleton) = (&self.rig, self.character().skeleton());
        let work = self
            .states
            .par_iter()
            .zip(out.par_chunks_mut(joints))
            .with_min_len(MIN_CHUNK);
        on(self.pool.as_ref(), || {
            work.for_each(|(state, out)| {
                let pose = state.pose(rig);
                transforms_into(skeleton, &pose.rotations, &pose.translations, space, out);
            })
        });
        Ok(())
    }

    /// Joints of the character's whole rig.
    pub fn joints(&self) -> usize {
        self.character().skeleton().len()
    }

    fn check_out(&self, len: usize, what: &str) -> Result<()> {
        let expected = self.len() * self.joints();
        if len == expected {
            return Ok(());
        }
        Err(Error::invalid(format!(
            "{what}: room for {len} joints given, {expected} needed"
        )))
    }
}

thread_local! {
    /// Each thread's step scratch (candidates, their weights, forward kinematics, the IK's
    /// matrices): what a step fills and reads within itself, grown to the worst step once per
    /// thread instead of once per character. Retrieval alone can list every stored pose (a
    /// target beyond the reach volume): kept per character, that is 16 bytes a stored pose each.
    static SCRATCH: Cell<Scratch> = Cell::new(Scratch::default());
}

/// One step of a character on its thread's scratch (so a character of a batch keeps no
/// candidate weights). A step reads no scratch it has not written, so a lent one steps as a lone
/// solver's own would (the identity tests hold it to that).
fn step_on_lent_scratch(
    rig: &Rig,
    settings: &SolverSettings,
    state: &mut State,
    targets: &[DVec3],
    aims: &Aims,
    root: RootInput,
) -> Result<Solution> {
    let mut lent = SCRATCH.take();
    let solution = step::step(rig, settings, state, &mut lent, targets, aims, root);
    SCRATCH.set(lent);
    solution
}

/// One character's part of a step: its index, state, settings, solution and targets.
type StepItem<'a> = (
    usize,
    (
        ((&'a mut State, &'a Arc<SolverSettings>), &'a mut Solution),
        &'a [DVec3],
    ),
);

/// `work` on `pool` (rayon's global pool when `None`).
fn on<R: Send>(pool: Option<&rayon::ThreadPool>, work: impl FnOnce() -> R + Send) -> R {
    match pool {
        Some(pool) => pool.install(work),
        None => work(),
    }
}

/// A pool of `threads` threads.
fn thread_pool(threads: usize) -> Result<rayon::ThreadPool> {
    if !(1..=MAX_THREADS).contains(&threads) {
        return Err(Error::invalid(format!(
            "threads must be 1 to {MAX_THREADS}, got {threads}"
        )));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|k| format!("posefield-batch-{k}"))
        .build()
        .map_err(|e| Error::invalid(format!("could not start {threads} threads: {e}")))
}

/// The first item `check` rejects, with its index.
fn first_error<T>(items: &[T], check: impl Fn(&T) -> Result<()>) -> Option<(usize, Error)> {
    items
        .iter()
        .enumerate()
        .find_map(|(k, item)| check(item).err().map(|e| (k, e)))
}

/// An error naming the [`SHARED_SETTINGS`] in which `settings` differ from the rig's `shared`
/// ones.
pub(super) fn check_shared(shared: &SolverSettings, settings: &SolverSettings) -> Result<()> {
    let changed: Vec<&str> = changed_settings(shared, settings)?
        .into_iter()
        .filter(|name| SHARED_SETTINGS.contains(name))
        .collect();
    if changed.is_empty() {
        return Ok(());
    }
    Err(Error::invalid(format!(
        "{} cannot change per character (every character of a rig shares {}); make another \
         rig for other values",
        list_choices(changed),
        list_choices(SHARED_SETTINGS)
    )))
}

/// The names of the settings whose values differ.
fn changed_settings(old: &SolverSettings, new: &SolverSettings) -> Result<Vec<&'static str>> {
    let json = |s: &SolverSettings| {
        serde_json::to_value(s).map_err(|e| Error::invalid(format!("settings: {e}")))
    };
    let (old, new) = (json(old)?, json(new)?);
    Ok(SolverSettings::FIELDS
        .iter()
        .map(|f| f.name)
        .filter(|&name| old.get(name) != new.get(name))
        .collect())
}
