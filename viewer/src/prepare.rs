//! Terrain and rain made off the frame loop. A [`Job`] holds what a worker thread needs to make a new terrain
//! (the map generated or read, its morphology, its mesh and basin colours) and the rain's simulation on it (the
//! lake tree included); a [`Worker`] runs one on its own thread, reporting [`Progress`] step by step and stopping at
//! the next step when cancelled; the scene takes the result in with
//! [`DemoScene::install`](crate::demo::DemoScene::install), on the frame loop's thread, in one short step.
//!
//! ```no_run
//! use viewer::demo::{DemoParams, DemoScene};
//! use viewer::prepare::Worker;
//!
//! let mut scene = DemoScene::build(&DemoParams { iterations: 5, ..DemoParams::default() })?;
//! let mut worker = Worker::start(scene.job(&DemoParams::default()));
//! let prepared = loop {
//!     // … draw frames meanwhile …
//!     if let Some(done) = worker.try_finish() {
//!         break done.map_err(|e| e as Box<dyn std::error::Error>)?;
//!     }
//! };
//! scene.install(prepared)?;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use terrain::HeightMap;
use water::Simulation;

use crate::demo::{DemoParams, TerrainMesh};

/// An error of a job (sent back from the worker's thread).
pub type JobError = Box<dyn std::error::Error + Send + Sync>;

/// How far a job is: the step it runs, how many of its steps are done, and whether it was cancelled.
#[derive(Debug, Default)]
pub struct Progress {
    step: Mutex<&'static str>,
    done: AtomicU32,
    total: AtomicU32,
    cancel: AtomicBool,
}

/// Why a job stopped without a result.
#[derive(Debug, thiserror::Error)]
#[error("cancelled")]
pub struct Cancelled;

impl Progress {
    /// A job of `total` steps, none done.
    pub fn new(total: u32) -> Progress {
        Progress { total: AtomicU32::new(total.max(1)), ..Progress::default() }
    }

    /// Starts the next step, named `step`, the previous one done — or stops the job if it was cancelled.
    pub fn begin(&self, step: &'static str) -> Result<(), Cancelled> {
        if self.cancel.load(Ordering::Relaxed) {
            return Err(Cancelled);
        }
        let mut s = self.step.lock().unwrap_or_else(|e| e.into_inner());
        if !s.is_empty() {
            self.done.fetch_add(1, Ordering::Relaxed);
        }
        *s = step;
        Ok(())
    }

    /// The step running and the fraction of the steps done (0 to 1).
    pub fn snapshot(&self) -> (&'static str, f32) {
        let step = *self.step.lock().unwrap_or_else(|e| e.into_inner());
        let total = self.total.load(Ordering::Relaxed).max(1);
        (step, (self.done.load(Ordering::Relaxed) as f32 / total as f32).min(1.0))
    }

    /// Asks the job to stop at its next step.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether [`cancel`](Self::cancel) was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// What a worker needs to make the terrain and rain of some parameters (see
/// [`DemoScene::job`](crate::demo::DemoScene::job)).
pub struct Job {
    pub(crate) params: DemoParams,
    /// The scene's map, when the terrain stays and only the rain is made anew.
    pub(crate) map: Option<Arc<HeightMap>>,
    /// Whether the rain's simulation is made.
    pub(crate) water: bool,
}

/// What a job made, for [`DemoScene::install`](crate::demo::DemoScene::install).
pub struct Prepared {
    /// The parameters it was made for.
    pub params: DemoParams,
    /// A new terrain: its map, its mesh and the rain-watershed basin of each vertex (for the hover).
    pub terrain: Option<(Arc<HeightMap>, TerrainMesh, Vec<u32>)>,
    /// A new rain (`Some(None)`: no rain).
    pub water: Option<Option<Simulation>>,
}

impl Job {
    /// The parameters it makes.
    pub fn params(&self) -> &DemoParams {
        &self.params
    }

    /// How many steps [`run`](Self::run) reports.
    pub fn steps(&self) -> u32 {
        let terrain = if self.map.is_none() {
            2 + self.params.morphology.is_some() as u32 + self.params.basins as u32
        } else {
            0
        };
        terrain + self.water as u32
    }

    /// Makes the terrain and the rain, reporting each step to `progress`.
    pub fn run(self, progress: &Progress) -> Result<Prepared, JobError> {
        let (terrain, map) = match self.map {
            Some(map) => (None, map),
            None => {
                let (map, geometry) = crate::demo::terrain_mesh(&self.params, progress)?;
                let basins = crate::demo::hover_basins(&map);
                let map = Arc::new(map);
                (Some((map.clone(), geometry, basins)), map)
            }
        };
        let water = if self.water {
            progress.begin("rain and lakes")?;
            let w = &self.params.water;
            Some(if w.rain { Some(w.simulation(&map)?) } else { None })
        } else {
            None
        };
        Ok(Prepared { params: self.params, terrain, water })
    }
}

/// A job running on its own thread.
pub struct Worker {
    params: DemoParams,
    progress: Arc<Progress>,
    state: State,
    started: std::time::Instant,
}

enum State {
    Running(JoinHandle<Result<Prepared, JobError>>),
    /// The thread could not be started.
    Failed(String),
    Taken,
}

impl Worker {
    /// Starts `job` on a new thread.
    pub fn start(job: Job) -> Worker {
        let params = job.params.clone();
        let progress = Arc::new(Progress::new(job.steps()));
        let p = progress.clone();
        let state = match std::thread::Builder::new().name("terrain worker".into()).spawn(move || job.run(&p)) {
            Ok(h) => State::Running(h),
            Err(e) => State::Failed(format!("no worker thread: {e}")),
        };
        Worker { params, progress, state, started: std::time::Instant::now() }
    }

    /// The parameters it makes.
    pub fn params(&self) -> &DemoParams {
        &self.params
    }

    /// The step running and the fraction done.
    pub fn progress(&self) -> (&'static str, f32) {
        self.progress.snapshot()
    }

    /// Seconds since it started.
    pub fn elapsed(&self) -> f32 {
        self.started.elapsed().as_secs_f32()
    }

    /// Stops it: the thread ends at its next step and its result is dropped.
    pub fn cancel(self) {
        self.progress.cancel();
    }

    /// The result, once the thread is done (`None` while it runs, and after the result was taken).
    pub fn try_finish(&mut self) -> Option<Result<Prepared, JobError>> {
        match std::mem::replace(&mut self.state, State::Taken) {
            State::Running(h) if !h.is_finished() => {
                self.state = State::Running(h);
                None
            }
            State::Running(h) => Some(h.join().unwrap_or_else(|_| Err("the terrain worker panicked".into()))),
            State::Failed(why) => Some(Err(why.into())),
            State::Taken => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demo::DemoScene;

    fn small() -> DemoParams {
        let mut p = DemoParams { iterations: 5, ..DemoParams::default() };
        p.water.warmup_s = 0.1;
        p
    }

    #[test]
    fn a_worker_makes_what_apply_makes_while_the_caller_goes_on() {
        let next = DemoParams { iterations: 8, basins: true, ..small() };
        let mut scene = DemoScene::build(&small()).unwrap();
        assert!(scene.needs_job(&next));
        let job = scene.job(&next);
        assert_eq!(job.steps(), 4, "generate, mesh, basins, rain");
        let mut worker = Worker::start(job);
        let (mut polls, mut steps) = (0u64, Vec::new());
        let prepared = loop {
            let (step, done) = worker.progress();
            assert!((0.0..=1.0).contains(&done));
            if !step.is_empty() && steps.last() != Some(&step) {
                steps.push(step);
            }
            if let Some(r) = worker.try_finish() {
                break r.unwrap();
            }
            polls += 1;
            std::thread::yield_now();
        };
        assert!(polls > 0, "the caller ran while the worker did");
        assert!(
            steps.iter().all(|s| ["generating the terrain", "mesh", "watershed basins", "rain and lakes"].contains(s))
        );
        assert!(worker.try_finish().is_none(), "the result is taken once");
        scene.install(prepared).unwrap();
        let mut same = DemoScene::build(&small()).unwrap();
        same.apply(&next).unwrap();
        assert_eq!(scene.params, next);
        assert_eq!(scene.map.data(), same.map.data(), "the same terrain as a synchronous apply");
        assert_eq!(scene.water_status().map(|w| w.pits), same.water_status().map(|w| w.pits));
    }

    #[test]
    fn a_cancelled_job_stops_at_its_next_step_and_changes_nothing() {
        let scene = DemoScene::build(&small()).unwrap();
        let next = DemoParams { iterations: 7, ..small() };
        let progress = Progress::new(3);
        progress.cancel();
        let err = scene.job(&next).run(&progress).err().expect("cancelled");
        assert!(err.downcast_ref::<Cancelled>().is_some(), "{err}");
        assert_eq!(scene.params, small());
        // A worker cancelled at once never blocks the caller.
        let w = Worker::start(scene.job(&next));
        w.cancel();
    }

    #[test]
    fn only_the_rain_is_made_when_the_terrain_stays() {
        let scene = DemoScene::build(&small()).unwrap();
        let mut next = small();
        next.water.rate_mm_h *= 2.0;
        let job = scene.job(&next);
        assert_eq!(job.steps(), 1);
        let prepared = job.run(&Progress::new(1)).unwrap();
        assert!(prepared.terrain.is_none() && matches!(prepared.water, Some(Some(_))));
        // An appearance change needs no job at all.
        let wire = DemoParams { polygon_mode: scenegraph::PolygonMode::Line, ..small() };
        assert!(!scene.needs_job(&wire));
    }
}
