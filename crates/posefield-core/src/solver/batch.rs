//! A crowd: many characters on one database, stepped together.
//!
//! A batch is one [`Rig`] (the database retargeted onto the character, the chains, the neutral
//! pose: everything a character only reads) and one [`State`] and [`StepSettings`] per
//! character, each stepped by [`step()`](super::step()). A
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

use super::aims::Aims;
use super::checks::wrong_length;
use super::context::{Scratch, Solution};
use super::input::{check_weight, FlatRoot, FlatStep, StepInput};
use super::rig::Rig;
use super::root::RootInput;
use super::settings::{SolverSettings, StepSettings};
use super::state::State;
use super::step;
use crate::character::Character;
use crate::database::PoseDatabase;
use crate::error::{Error, Result};
use crate::pose::{transforms_into, Pose, Space, Transform};
use crate::settings::Settings;

/// Most characters one batch holds (about 4 KB of state each).
pub const MAX_CHARACTERS: usize = 1_000_000;

/// Most threads a batch's own pool may have.
pub const MAX_THREADS: usize = 1024;

/// Characters given to one thread at a time: a step is microseconds, a task switch a fraction of
/// one, so chunks of this many keep rayon's overhead small while still balancing the threads.
const MIN_CHUNK: usize = 16;

/// Many characters' steps as flat arrays (world space, rig units): a [`FlatStep`] whose arrays
/// hold each character's numbers in turn (3 per effector per character for the targets, 4 for
/// the orientations; the look-at point one for all or one per character; the roots 7 per
/// character), the orientation weight one for all.
pub type FlatBatch<'a> = FlatStep<'a>;

/// Character `k`'s step of `flat` (of `n`, `e` effectors each), the lengths checked.
fn character_step<'a>(flat: &FlatBatch<'a>, k: usize, (n, e): (usize, usize)) -> FlatStep<'a> {
    let slice = |v: &'a [f64], m: usize| -> &'a [f64] {
        match v.len() == m * n {
            true => &v[k * m..(k + 1) * m],
            false => v,
        }
    };
    FlatStep {
        targets: slice(flat.targets, 3 * e),
        orientations: slice(flat.orientations, 4 * e),
        orientation_weight: flat.orientation_weight,
        look_at: slice(flat.look_at, 3),
        root: match flat.root {
            FlatRoot::Keep => FlatRoot::Keep,
            FlatRoot::Given(r) => FlatRoot::Given(slice(r, 7)),
            FlatRoot::Ground(r) => FlatRoot::Ground(slice(r, 7)),
        },
    }
}

/// Checks every length of `flat` for `n` characters of `e` effectors (a message made only for
/// an error: a step allocates nothing).
fn check_batch(flat: &FlatBatch, (n, e): (usize, usize)) -> Result<()> {
    check_weight(flat.orientation_weight)?;
    let per = || format!("for each of {e} effector(s) of {n} character(s)");
    let targets = || format!("{} (x, y, z {})", 3 * e * n, per());
    expect_len("targets", flat.targets, &[3 * e * n], targets)?;
    let four = || format!("{} (x, y, z, w {}) or 0 for none", 4 * e * n, per());
    expect_len("orientations", flat.orientations, &[0, 4 * e * n], four)?;
    let look = || {
        let each = 3 * n;
        format!("3 (one point for every character), {each} (one per character) or 0")
    };
    expect_len("look_at", flat.look_at, &[0, 3, 3 * n], look)?;
    let seven = || {
        format!(
            "{} (x, y, z, qx, qy, qz, qw for each of {n} character(s))",
            7 * n
        )
    };
    match flat.root {
        FlatRoot::Keep => Ok(()),
        FlatRoot::Given(r) | FlatRoot::Ground(r) => expect_len("roots", r, &[7 * n], seven),
    }
}

/// Many characters on one rig, each with its own state and settings, stepped together on a
/// thread pool.
pub struct SolverBatch {
    rig: Arc<Rig>,
    /// Each character's settings (shared until one is given its own), state, input buffers and
    /// last solution.
    settings: Vec<Arc<StepSettings>>,
    states: Vec<State>,
    inputs: Vec<StepInput>,
    solutions: Vec<Solution>,
    /// The batch's own threads; `None`: rayon's global pool.
    pool: Option<rayon::ThreadPool>,
    /// The threads asked for (`None`: the global pool's).
    threads: Option<usize>,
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
        check_count(count)?;
        settings.validate()?;
        let rig = Arc::new(Rig::new(db, character, &settings.rig)?);
        SolverBatch::on_rig(rig, settings.step, count, threads)
    }

    /// `count` characters on `rig` (shared with others: no retargeting here), each at the
    /// neutral pose and the default root, under `settings`. `threads` as for
    /// [`SolverBatch::new`]; a batch of one thread, or of fewer than 32 characters, steps on the
    /// calling thread (as a lone solver does: no hand-off to a pool).
    pub fn on_rig(
        rig: Arc<Rig>,
        settings: StepSettings,
        count: usize,
        threads: Option<usize>,
    ) -> Result<SolverBatch> {
        check_count(count)?;
        settings.validate()?;
        settings.check_on(rig.settings())?;
        let pool = threads.map(thread_pool).transpose()?;
        let state = State::new(&rig);
        let settings = Arc::new(settings);
        Ok(SolverBatch {
            settings: vec![settings; count],
            states: vec![state; count],
            inputs: vec![StepInput::default(); count],
            solutions: vec![Solution::default(); count],
            rig,
            pool,
            threads,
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

    /// Character `index`'s state.
    pub fn state(&self, index: usize) -> Result<&State> {
        Ok(&self.states[self.checked(index)?])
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
        let (n, e) = (self.len(), self.effectors());
        if targets.len() != n * e {
            return Err(Error::invalid(format!(
                "{} targets given for {n} characters of {e} effector(s): {} expected",
                targets.len(),
                n * e
            )));
        }
        if roots.is_some_and(|r| r.len() != n) {
            let given = roots.map_or(0, <[Transform]>::len);
            return Err(Error::invalid(format!(
                "{given} roots given for {n} characters"
            )));
        }
        if !aims.is_empty() && aims.len() != n {
            return Err(Error::invalid(format!(
                "{} aims given for {n} characters: give one per character, or none",
                aims.len()
            )));
        }
        let none = Aims::default();
        for (k, input) in self.inputs.iter_mut().enumerate() {
            let root = roots.map_or(RootInput::Keep, |r| RootInput::Given(r[k]));
            let targets = &targets[k * e..(k + 1) * e];
            input
                .set(e, targets, aims.get(k).unwrap_or(&none), root)
                .map_err(|err| of_character(k, err))?;
        }
        self.step_inputs()
    }

    /// One time step of every character as `flat` asks (see [`FlatBatch`]); every length and
    /// value is checked before any character moves: an error changes nothing. Allocates nothing
    /// once the inputs' buffers have grown (on the calling thread: see [`SolverBatch::on_rig`]).
    pub fn step_flat(&mut self, flat: &FlatBatch) -> Result<()> {
        let sizes = (self.len(), self.effectors());
        check_batch(flat, sizes)?;
        for (k, input) in self.inputs.iter_mut().enumerate() {
            let one = character_step(flat, k, sizes);
            input
                .read(sizes.1, &one)
                .map_err(|err| of_character(k, err))?;
        }
        self.step_inputs()
    }

    /// Steps every character on its input (checked), after checking what depends on each
    /// character's state, before any moves.
    fn step_inputs(&mut self) -> Result<()> {
        let rig = &self.rig;
        for (k, (state, input)) in self.states.iter().zip(&self.inputs).enumerate() {
            step::check(rig, state, input).map_err(|err| of_character(k, err))?;
        }
        let on_caller = self.steps_on_caller();
        let one = |(k, (((state, settings), solution), input)): StepItem<'_>| -> Result<()> {
            *solution = step_on_lent_scratch(rig, settings, state, input)
                .map_err(|err| of_character(k, err))?;
            Ok(())
        };
        if on_caller {
            let (states, solutions) = (self.states.iter_mut(), self.solutions.iter_mut());
            let work = states.zip(&self.settings).zip(solutions).zip(&self.inputs);
            return work.enumerate().try_for_each(one);
        }
        let work = self
            .states
            .par_iter_mut()
            .zip(self.settings.par_iter())
            .zip(self.solutions.par_iter_mut())
            .zip(self.inputs.par_iter())
            .enumerate()
            .with_min_len(MIN_CHUNK);
        on(self.pool.as_ref(), || work.try_for_each(one))
    }

    /// Whether a step runs on the calling thread rather than a pool: one thread asked for, or
    /// too few characters to share out (fewer than two chunks of `MIN_CHUNK`, which rayon would
    /// not split either). Then no thread waits for another, and nothing is queued (a pool's
    /// queue allocates a block every few dozen hand-offs): a lone solver's step.
    fn steps_on_caller(&self) -> bool {
        self.threads == Some(1) || self.len() < 2 * MIN_CHUNK
    }

    /// Every character (`None`) or one back to the neutral pose and the default root.
    pub fn reset(&mut self, index: Option<usize>) -> Result<()> {
        let range = match index {
            Some(k) => self.checked(k)?..k + 1,
            None => 0..self.len(),
        };
        for k in range {
            self.states[k].restart(&self.rig);
            self.solutions[k] = Solution::default();
        }
        Ok(())
    }

    /// Character `index` back to the neutral pose (or `pose`) at `root`, as [`State::reset`]
    /// says.
    pub fn reset_at(
        &mut self,
        index: usize,
        pose: Option<&Pose>,
        root: Option<Transform>,
    ) -> Result<()> {
        let k = self.checked(index)?;
        self.states[k].reset(&self.rig, pose, root)?;
        self.solutions[k] = Solution::default();
        Ok(())
    }

    /// Character `index`'s settings.
    pub fn settings(&self, index: usize) -> Result<&StepSettings> {
        Ok(&self.settings[self.checked(index)?])
    }

    /// New step settings for character `index`, its state kept.
    pub fn set_settings(&mut self, index: usize, settings: StepSettings) -> Result<()> {
        let k = self.checked(index)?;
        settings.validate()?;
        settings.check_on(self.rig.settings())?;
        self.settings[k] = Arc::new(settings);
        Ok(())
    }

    /// Character `index`'s settings with `given` (a JSON object of setting names to values)
    /// merged in, as [`SolverBatch::set_settings`] takes them; a setting every character of the
    /// rig shares is refused.
    pub fn with_settings(
        &self,
        index: usize,
        given: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<StepSettings> {
        self.settings(index)?.merged_for(self.rig.settings(), given)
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

    /// Every character's root (`world_from_root`) now into `out` (one per character).
    pub fn roots_into(&self, out: &mut [Transform]) -> Result<()> {
        if out.len() != self.len() {
            return Err(wrong_length(
                "roots",
                out.len(),
                &format!("{} (one per character)", self.len()),
            ));
        }
        for (o, s) in out.iter_mut().zip(&self.states) {
            *o = s.world_from_root();
        }
        Ok(())
    }

    /// Every character's effector distances to their targets after the last step, cm
    /// (`len() × effectors()`).
    pub fn residuals_cm(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.len() * self.effectors()];
        self.residuals_into(&mut out)
            .map_or_else(|_| Vec::new(), |()| out)
    }

    /// [`SolverBatch::residuals_cm`] into `out` (`len() × effectors()`).
    pub fn residuals_into(&self, out: &mut [f64]) -> Result<()> {
        let e = self.effectors();
        if out.len() != self.len() * e {
            let expected = format!("{} ({e} per character)", self.len() * e);
            return Err(wrong_length("residuals", out.len(), &expected));
        }
        for (o, s) in out.chunks_exact_mut(e.max(1)).zip(&self.states) {
            o.copy_from_slice(s.residuals_cm());
        }
        Ok(())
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
            work.try_for_each(|((state, r), t)| state.pose_into(rig, r, t))
        })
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

/// `err` of character `k`.
fn of_character(k: usize, err: Error) -> Error {
    let message = format!("character {k}: {err}");
    match err {
        Error::WrongLength(_) => Error::WrongLength(message),
        _ => Error::invalid(message),
    }
}

/// Checks `values` has one of the lengths `allowed` (`expected` says them, for the message).
fn expect_len(
    what: &str,
    values: &[f64],
    allowed: &[usize],
    expected: impl FnOnce() -> String,
) -> Result<()> {
    match allowed.contains(&values.len()) {
        true => Ok(()),
        false => Err(wrong_length(what, values.len(), &expected())),
    }
}

fn check_count(count: usize) -> Result<()> {
    if (1..=MAX_CHARACTERS).contains(&count) {
        return Ok(());
    }
    Err(Error::invalid(format!(
        "a batch holds 1 to {MAX_CHARACTERS} characters, {count} asked for"
    )))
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
    settings: &StepSettings,
    state: &mut State,
    input: &StepInput,
) -> Result<Solution> {
    let mut lent: Scratch = SCRATCH.take();
    let solution = step::step(rig, settings, state, &mut lent, input);
    SCRATCH.set(lent);
    solution
}

/// One character's part of a step: its index, state, settings, solution and input.
type StepItem<'a> = (
    usize,
    (
        ((&'a mut State, &'a Arc<StepSettings>), &'a mut Solution),
        &'a StepInput,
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
