//! A demand-driven render farm (the seed paper's §3.3): one master and any number of
//! workers, each a process of its own with the scene loaded, exchanging messages over a
//! [`Link`] — MPI between machines ([`mpi`], behind the `mpi` feature), channels between
//! threads ([`local`], for tests and for one machine).
//!
//! ```text
//! worker ──Hello{inputs hash}──▶ master        (every rank loaded the same scene and crex?)
//! master ──Job{size, samples, tiles}──▶ every worker
//! worker ──Want──▶ master ──Tile{i, its map, its budget} | NoMore──▶ worker
//!                               (one Want per thread and PREFETCH more: tiles wait queued)
//! worker ──Done{i, film, rays, seconds} + Want──▶ master        … until every tile is back
//! master ──Finish──▶ worker ──Bye{wall, busy}──▶ master
//! master ──Abort{code}──▶ every worker          (a worker failed, or the master did)
//! ```
//!
//! The master makes the snapshot and the importance map, cuts the image into the render's
//! tiles ([`crate::render::tiles_of`]: fixed, or balanced by predicted cost) and hands them
//! out most expensive first, so that the last tiles to finish are the cheap ones. Each tile
//! carries its own part of the importance map and of the budget, so that nothing of the size
//! of the image is sent before the first tile: workers start at once however many there
//! are, and the bytes sent grow with the image, not with the workers. A tile's
//! film is a pure function of the inputs and the tile ([`crate::render::render_rect`]), and
//! the image of disjoint tiles does not depend on the tiling, so the farm's image is
//! bit-identical to the single-process render of the same inputs, whichever worker renders
//! which tile.
//!
//! Failures end the farm with a [`FarmError`] naming the rank (and the tile): a worker that
//! could not load its inputs, whose inputs differ from the master's (a hash of the scene,
//! the plan and the options), whose tile render failed or panicked. The master then tells
//! every worker to stop ([`Master`]'s drop does it on any early return), so no rank waits
//! for ever, and nothing is written. A rank killed outright is MPI's to report: `mpirun`
//! ends the job, and the master, which writes only at the end, leaves no partial image.
//!
//! [`sim`] predicts the farm on more workers than the machine has, from measured tile
//! costs and a stated message cost.

pub mod local;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod sim;

use std::collections::hash_map::DefaultHasher;
use std::fmt;
use std::hash::{Hash, Hasher};
use std::ops::Range;
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::backend::PlanStats;
use crate::film::{Film, Image};
use crate::importance::ImportanceMap;
use crate::irradiance::{IrradianceCache, SharedCache};
use crate::render::{self, RenderOptions, Rendered, RenderedTile, SampleBudget};
use crate::scene::Scene;
use crate::scene_plan::ScenePlan;
use crate::tiles::Rect;
use crate::wavefront::TraceStats;

/// The master's rank.
pub const MASTER: usize = 0;

/// One process's end of the farm's messages: whole messages of bytes to and from ranks.
pub trait Link {
    /// This process's rank (0 is the master).
    fn rank(&self) -> usize;
    /// Ranks in the farm, the master included.
    fn size(&self) -> usize;
    /// Sends `message` to `to`.
    fn send(&mut self, to: usize, message: &[u8]) -> Result<(), LinkError>;
    /// The next message from any rank, with its sender, or `None` if none has arrived.
    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>, LinkError>;
}

impl Link for Box<dyn Link> {
    fn rank(&self) -> usize {
        (**self).rank()
    }
    fn size(&self) -> usize {
        (**self).size()
    }
    fn send(&mut self, to: usize, message: &[u8]) -> Result<(), LinkError> {
        (**self).send(to, message)
    }
    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>, LinkError> {
        (**self).try_receive()
    }
}

/// A link that no longer carries messages.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LinkError(pub String);

impl fmt::Display for LinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Waits for the next message, polling: MPI's blocking receive spins on a core, which on a
/// machine whose cores render is a core lost. The pause grows from 20 µs to 100 µs while
/// nothing arrives: a master answers a worker within a tenth of a millisecond (tiles at the
/// end of a render take about a millisecond), at a few thousand wake-ups a second.
fn receive(link: &mut dyn Link) -> Result<(usize, Vec<u8>), LinkError> {
    poll(|| link.try_receive())
}

/// Calls `try_once` until it has something, with [`receive`]'s growing pauses between.
fn poll<T>(mut try_once: impl FnMut() -> Result<Option<T>, LinkError>) -> Result<T, LinkError> {
    let mut pause = Duration::from_micros(20);
    loop {
        if let Some(m) = try_once()? {
            return Ok(m);
        }
        std::thread::sleep(pause);
        pause = (pause * 2).min(MASTER_PAUSE);
    }
}

/// The longest pause of a master waiting for a message.
const MASTER_PAUSE: Duration = Duration::from_micros(100);
/// The longest pause of a worker waiting for the master (it wakes at once when one of its
/// tiles is done).
const WORKER_PAUSE: Duration = Duration::from_micros(250);

/// What a worker sends the master.
#[derive(Debug, Serialize, Deserialize)]
enum ToMaster {
    /// The hash of the worker's inputs and its threads, or why it has none.
    Hello(Result<Hello, String>),
    /// One thread is idle: the next tile, please.
    Want,
    /// A rendered tile.
    Done(TileDone),
    /// A tile's render failed.
    Failed { tile: u32, message: String },
    /// The answer to `Finish`: wall and busy (thread-)seconds since the job arrived.
    Bye { wall: f64, busy: f64 },
}

/// A worker's hello: the hash of its inputs, its render threads, and the cores it may run
/// on (its CPU affinity: MPI binds ranks to cores unless told not to).
#[derive(Debug, Serialize, Deserialize)]
struct Hello {
    inputs: u64,
    threads: u32,
    cores: u32,
}

/// A rendered tile on the wire.
#[derive(Debug, Serialize, Deserialize)]
struct TileDone {
    tile: u32,
    sums: Vec<[f64; 3]>,
    stats: TraceStats,
    plan_stats: PlanStats,
    /// Seconds from the job's arrival at the worker to the tile's start.
    started: f64,
    seconds: f64,
}

/// What the master sends a worker.
#[derive(Debug, Serialize, Deserialize)]
enum ToWorker {
    /// What every tile of the render shares.
    Job(Job),
    /// Render this tile of the job.
    Tile(TileOrder),
    /// No tile is left for this request.
    NoMore,
    /// Every tile is back: say goodbye.
    Finish,
    /// Stop now and exit with this code (the master reports why).
    Abort(u8),
}

/// What the tiles of a render share, as sent.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Job {
    width: u32,
    height: u32,
    importance: bool,
    budget: BudgetKind,
    samples: Range<u32>,
    tiles: Vec<Rect>,
    cache: Option<SharedCache>,
}

/// The kind of the render's [`SampleBudget`]; a per-pixel one travels with each tile.
#[derive(Clone, Debug, Serialize, Deserialize)]
enum BudgetKind {
    Uniform(u32),
    PerPixel,
    Ranges,
}

/// A tile with its part of the importance map and of the budget, row by row.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct TileOrder {
    index: u32,
    importance: Option<Vec<f32>>,
    budget: TileBudget,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
enum TileBudget {
    Uniform,
    Counts(Vec<u32>),
    Ranges(Vec<Range<u32>>),
}

/// What a worker renders a tile with: an importance map and a budget of the image's size
/// that are the master's over the tile (elsewhere they are blank, and the tile reads only
/// its own pixels), and the render's sample indices.
#[derive(Clone, Debug)]
pub struct Work {
    /// The importance map, if the render has one.
    pub importance: Option<ImportanceMap>,
    /// The sample indices each pixel renders.
    pub budget: SampleBudget,
    /// The range of sample indices of the render.
    pub samples: Range<u32>,
    /// The render's irradiance cache, if it has one: the master's records, with the bands
    /// and accuracies of the tile's pixels to be set ([`IrradianceCache::set_pixels`]).
    pub cache: Option<IrradianceCache>,
}

impl Job {
    /// A blank work of the job's size.
    fn blank(&self) -> Work {
        let n = self.width as usize * self.height as usize;
        Work {
            importance: self
                .importance
                .then(|| ImportanceMap::uniform(self.width, self.height, 0.0)),
            budget: match self.budget {
                BudgetKind::Uniform(k) => SampleBudget::Uniform(k),
                BudgetKind::PerPixel => SampleBudget::PerPixel(vec![0; n]),
                BudgetKind::Ranges => SampleBudget::Ranges(vec![0..0; n]),
            },
            samples: self.samples.clone(),
            cache: self
                .cache
                .clone()
                .map(|c| IrradianceCache::for_tiles(c, self.width, self.height)),
        }
    }
}

impl Work {
    /// Writes a tile's map and budget into this work.
    fn fill(&mut self, rect: Rect, order: &TileOrder, width: u32) -> Result<(), String> {
        let area = (rect.2 * rect.3) as usize;
        match (&mut self.importance, &order.importance) {
            (Some(map), Some(values)) => map
                .set_region(rect, values)
                .map_err(|e| format!("the tile's importance: {e}"))?,
            (None, None) => {}
            _ => return Err("a tile's importance does not match the job".into()),
        }
        let pixels = (rect.1..rect.1 + rect.3)
            .flat_map(|y| (rect.0..rect.0 + rect.2).map(move |x| (y * width + x) as usize));
        match (&mut self.budget, &order.budget) {
            (SampleBudget::Uniform(_), TileBudget::Uniform) => {}
            (SampleBudget::PerPixel(all), TileBudget::Counts(c)) if c.len() == area => {
                for (p, &v) in pixels.zip(c) {
                    all[p] = v;
                }
            }
            (SampleBudget::Ranges(all), TileBudget::Ranges(r)) if r.len() == area => {
                for (p, v) in pixels.zip(r) {
                    all[p] = v.clone();
                }
            }
            _ => return Err("a tile's budget does not match the job".into()),
        }
        Ok(())
    }
}

/// The tile `rect`'s order: its map and budget from the master's.
fn order_of(
    index: u32,
    rect: Rect,
    width: u32,
    importance: Option<&ImportanceMap>,
    budget: &SampleBudget,
) -> TileOrder {
    let pixels = (rect.1..rect.1 + rect.3)
        .flat_map(|y| (rect.0..rect.0 + rect.2).map(move |x| y * width + x));
    TileOrder {
        index,
        importance: importance.map(|m| m.region(rect)),
        budget: match budget {
            SampleBudget::Uniform(_) => TileBudget::Uniform,
            SampleBudget::PerPixel(c) => {
                TileBudget::Counts(pixels.map(|p| c[p as usize]).collect())
            }
            SampleBudget::Ranges(r) => {
                TileBudget::Ranges(pixels.map(|p| r[p as usize].clone()).collect())
            }
        },
    }
}

fn encode<T: Serialize>(message: &T) -> Vec<u8> {
    postcard::to_stdvec(message).expect("the farm's messages always serialise")
}

fn decode<'a, T: Deserialize<'a>>(bytes: &'a [u8], from: usize) -> Result<T, FarmError> {
    postcard::from_bytes(bytes).map_err(|e| FarmError::Protocol {
        rank: from,
        message: format!("an unreadable message ({e}): are all ranks the same crex build?"),
    })
}

/// The hash the ranks compare before rendering: the scene as built, the plan as bound (with
/// its pruning), every option that changes the image, and the tracer's version. Computed
/// with a fixed-key hasher, so equal inputs give equal hashes in every process of one build.
pub fn inputs_hash(scene: &Scene, plan: &ScenePlan, options: &RenderOptions) -> u64 {
    let mut h = DefaultHasher::new();
    env!("CARGO_PKG_VERSION").hash(&mut h);
    render::RENDERER_VERSION.hash(&mut h);
    scene.fingerprint().hash(&mut h);
    format!("{:?} {:?}", scene.camera, scene.settings).hash(&mut h);
    plan.checked().canonical().hash(&mut h);
    format!("{:?}", plan.plan()).hash(&mut h);
    options.seed.hash(&mut h);
    options.size.hash(&mut h);
    options.max_depth(scene).hash(&mut h);
    options.sampler.hash(&mut h);
    options.max_rays_per_pass.hash(&mut h);
    h.finish()
}

/// Why a farm render failed.
#[derive(Debug)]
pub enum FarmError {
    /// A worker could not make its inputs (its scene file, its crex).
    WorkerInputs {
        /// The worker's rank.
        rank: usize,
        /// Its error.
        message: String,
    },
    /// A worker's inputs differ from the master's.
    InputsMismatch {
        /// The worker's rank.
        rank: usize,
    },
    /// A worker failed to render a tile.
    Tile {
        /// The worker's rank.
        rank: usize,
        /// The tile's index.
        tile: u32,
        /// The tile.
        rect: Rect,
        /// What went wrong.
        message: String,
    },
    /// A message the protocol does not expect.
    Protocol {
        /// The sender's rank.
        rank: usize,
        /// What was wrong with it.
        message: String,
    },
    /// The link failed.
    Link(LinkError),
    /// The render could not start (the same refusals as [`render::render`]).
    Render(render::RenderError),
    /// The master told this worker to stop: the master reports why.
    Aborted(u8),
}

impl fmt::Display for FarmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FarmError::WorkerInputs { rank, message } => write!(f, "rank {rank}: {message}"),
            FarmError::InputsMismatch { rank } => write!(
                f,
                "rank {rank} has other inputs than rank 0 (the scene as loaded, the crex, or the options differ): every rank must render the same scene and crex"
            ),
            FarmError::Tile {
                rank,
                tile,
                rect,
                message,
            } => write!(
                f,
                "rank {rank} failed on tile {tile} ({}x{} at ({}, {})): {message}",
                rect.2, rect.3, rect.0, rect.1
            ),
            FarmError::Protocol { rank, message } => write!(f, "rank {rank}: {message}"),
            FarmError::Link(e) => write!(f, "the farm's link failed: {e}"),
            FarmError::Render(e) => e.fmt(f),
            FarmError::Aborted(code) => write!(f, "stopped by the master (exit {code})"),
        }
    }
}

impl std::error::Error for FarmError {}

impl From<LinkError> for FarmError {
    fn from(e: LinkError) -> FarmError {
        FarmError::Link(e)
    }
}

/// What each worker did, for `--stats`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct WorkerStats {
    /// The worker's rank.
    pub rank: usize,
    /// Its render threads.
    pub threads: u32,
    /// Tiles it rendered.
    pub tiles: u32,
    /// Thread-seconds spent rendering tiles.
    pub busy_seconds: f64,
    /// Seconds from the job's arrival to the end.
    pub wall_seconds: f64,
    /// Thread-seconds not spent rendering: `threads × wall − busy`.
    pub idle_seconds: f64,
    /// Bytes the master sent it.
    pub bytes_received: u64,
    /// Bytes it sent the master.
    pub bytes_sent: u64,
}

/// One tile of a farm render, for `--stats` and the simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TileStats {
    /// Index in the render's tiles.
    pub index: u32,
    /// The tile.
    pub rect: Rect,
    /// The rank that rendered it.
    pub rank: usize,
    /// Seconds from the job's arrival at its worker to its start there.
    #[serde(default)]
    pub started: f64,
    /// Its render's seconds on one thread.
    pub seconds: f64,
    /// Its predicted cost ([`render::predicted_cost`]: camera rays × plan steps × the
    /// snapshot's measured cost of a sample, when there is one).
    pub predicted: f64,
    /// Rays it traced, closest-hit and shadow: its work, free of the machine's noise.
    #[serde(default)]
    pub rays: u64,
    /// Bytes of its result message.
    pub result_bytes: u64,
    /// Bytes of the message that handed it out (its part of the map and budget).
    #[serde(default)]
    pub order_bytes: u64,
}

/// What a farm render did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FarmStats {
    /// Ranks, the master included.
    pub ranks: usize,
    /// Per worker.
    pub workers: Vec<WorkerStats>,
    /// Per tile, in the order the master handed them out.
    pub tiles: Vec<TileStats>,
    /// Bytes of the job message each worker received.
    pub job_bytes: u64,
    /// Seconds from the job's sending to the last tile's arrival.
    pub render_seconds: f64,
    /// The busiest worker's busy time over the mean: 1 is a perfect balance.
    pub load_balance: f64,
    /// Bytes sent by all ranks together.
    pub bytes_sent: u64,
}

/// The master's end of a farm. Dropping it before [`Master::render`] has finished tells every
/// worker to stop, so that a master that fails (a bad importance map, a refused option) never
/// leaves workers waiting.
pub struct Master<L: Link> {
    link: L,
    /// Per worker rank (index rank − 1), its threads once it has said hello.
    threads: Vec<u32>,
    finished: bool,
    warnings: Vec<String>,
    /// The exit code workers are told to stop with when the master fails.
    abort_code: u8,
    bytes: Vec<(u64, u64)>,
    /// Worker ranks of the link (1 to `remote`); a worker of the master's own threads, if it
    /// has one, is the worker after them, at index `remote` of `threads`.
    remote: usize,
    /// The link to the master's own worker while a render runs.
    local: Option<local::LocalLink>,
}

impl<L: Link> Master<L> {
    /// The master over `link` (rank 0). No message is exchanged yet.
    pub fn new(link: L) -> Master<L> {
        let workers = link.size().saturating_sub(1);
        Master {
            link,
            threads: vec![0; workers],
            finished: false,
            warnings: Vec::new(),
            abort_code: 1,
            bytes: vec![(0, 0); workers],
            remote: workers,
            local: None,
        }
    }

    /// The master renders tiles too, on `threads` threads of its own (a worker in its
    /// process, handed tiles as the others are), so that the master's machine does not
    /// idle while it hands out tiles. It counts as one more worker, named rank 0. With no
    /// other workers the master renders alone whatever this says.
    pub fn with_own_threads(mut self, threads: usize) -> Master<L> {
        if threads > 0 && self.threads.len() == self.remote {
            self.threads.push(threads.min(u32::MAX as usize) as u32);
            self.bytes.push((0, 0));
        }
        self
    }

    /// The rank a worker index names: the master's own worker is rank 0.
    fn rank_of(&self, from: usize) -> usize {
        if from > self.remote { MASTER } else { from }
    }

    /// What the workers' hellos warn of (threads beyond the cores a rank may run on).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Workers in the farm: the other ranks, and the master's own threads if it has them.
    pub fn workers(&self) -> usize {
        self.threads.len()
    }

    /// The exit code workers stop with if the master fails from here on.
    pub fn set_abort_code(&mut self, code: u8) {
        self.abort_code = code;
    }

    fn send(&mut self, to: usize, bytes: &[u8]) -> Result<(), FarmError> {
        self.bytes[to - 1].0 += bytes.len() as u64;
        match &mut self.local {
            Some(local) if to > self.remote => local.send(1, bytes)?,
            _ => self.link.send(to, bytes)?,
        }
        Ok(())
    }

    fn next(&mut self) -> Result<(usize, ToMaster), FarmError> {
        self.next_sized().map(|(from, m, _)| (from, m))
    }

    /// The next message, its sender and its size in bytes.
    fn next_sized(&mut self) -> Result<(usize, ToMaster, u64), FarmError> {
        let (from, bytes) = match &mut self.local {
            None => receive(&mut self.link)?,
            Some(local) => {
                let (own, link) = (self.remote + 1, &mut self.link);
                poll(|| match local.try_receive()? {
                    Some((_, m)) => Ok(Some((own, m))),
                    None => link.try_receive(),
                })?
            }
        };
        if from == MASTER || from > self.threads.len() {
            return Err(FarmError::Protocol {
                rank: from,
                message: "a message from a rank that is not a worker".into(),
            });
        }
        self.bytes[from - 1].1 += bytes.len() as u64;
        Ok((from, decode(&bytes, from)?, bytes.len() as u64))
    }

    /// Waits for every worker's hello and checks that its inputs hash to `inputs`: the first
    /// worker that could not load its inputs, or loaded other ones, fails the farm.
    pub fn agree(&mut self, inputs: u64) -> Result<(), FarmError> {
        let mut waiting = self.remote;
        let mut first_error = None;
        while waiting > 0 {
            let (from, message) = self.next()?;
            match message {
                ToMaster::Hello(hello) if self.threads[from - 1] == 0 => {
                    waiting -= 1;
                    let error = match hello {
                        Ok(h) if h.inputs == inputs => {
                            self.threads[from - 1] = h.threads.max(1);
                            if h.threads > h.cores {
                                self.warnings.push(format!(
                                    "rank {from} renders on {} threads but may run on {} core{} only (MPI binds ranks to cores: run `mpirun --bind-to none`, or `--map-by slot:PE={}` to give each rank its cores)",
                                    h.threads,
                                    h.cores,
                                    if h.cores == 1 { "" } else { "s" },
                                    h.threads
                                ));
                            }
                            continue;
                        }
                        Ok(_) => FarmError::InputsMismatch { rank: from },
                        Err(message) => FarmError::WorkerInputs {
                            rank: from,
                            message,
                        },
                    };
                    // The smallest failing rank is reported, whatever the arrival order.
                    self.threads[from - 1] = u32::MAX;
                    if first_error
                        .as_ref()
                        .is_none_or(|(r, _): &(usize, FarmError)| from < *r)
                    {
                        first_error = Some((from, error));
                    }
                }
                other => {
                    return Err(FarmError::Protocol {
                        rank: from,
                        message: format!("expected a hello, received {}", name_of(&other)),
                    });
                }
            }
        }
        match first_error {
            Some((_, e)) => {
                self.abort_code = 2;
                Err(e)
            }
            None => Ok(()),
        }
    }

    /// Renders on the workers what `render::render(scene, plan, importance, budget, samples,
    /// options)` renders, bit for bit, handing out tiles on demand; with no workers the
    /// master renders alone. With `cache`, what the render through that irradiance cache
    /// renders ([`crate::irradiance::render_cached`]): every worker receives its records.
    /// Call [`Master::agree`] first.
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        scene: &Scene,
        plan: &ScenePlan,
        importance: Option<&ImportanceMap>,
        budget: &SampleBudget,
        samples: Range<u32>,
        options: &RenderOptions,
        cache: Option<&IrradianceCache>,
    ) -> Result<(Rendered, FarmStats), FarmError> {
        render::validate(scene, plan, importance, budget, options).map_err(FarmError::Render)?;
        if self.remote == 0 {
            let out = match cache {
                None => render::render(scene, plan, importance, budget, samples, options),
                Some(c) => {
                    let tracer = options.tracer(scene).with_irradiance_cache(c);
                    render::render_traced(scene, plan, importance, budget, samples, options, tracer)
                }
            }
            .map_err(FarmError::Render)?;
            self.finished = true;
            let stats = FarmStats {
                ranks: 1,
                render_seconds: out.seconds,
                load_balance: 1.0,
                ..FarmStats::default()
            };
            return Ok((out, stats));
        }
        if self.threads.contains(&0) {
            return Err(FarmError::Protocol {
                rank: MASTER,
                message: "the farm renders only after every worker has agreed".into(),
            });
        }
        let own = self.threads.get(self.remote).map(|&t| t as usize);
        std::thread::scope(|threads| {
            let result = (|| {
                if let Some(own) = own {
                    let [mine, its]: [local::LocalLink; 2] = local::links(2)
                        .try_into()
                        .unwrap_or_else(|_| unreachable!("two links"));
                    self.local = Some(mine);
                    let renderer = tile_renderer(scene, plan, options);
                    threads.spawn(move || {
                        // Its failures come to the master as messages; an abort ends it.
                        let _ = serve(its, Ok(0), own, &renderer);
                    });
                    match self.next()? {
                        (from, ToMaster::Hello(Ok(_))) if from > self.remote => {}
                        _ => return Err(protocol(MASTER, "the master's own worker did not start")),
                    }
                }
                self.farm(scene, plan, importance, budget, samples, options, cache)
            })();
            if let Some(local) = &mut self.local {
                if result.is_err() {
                    let _ = local.send(1, &encode(&ToWorker::Abort(self.abort_code)));
                }
            }
            // The master's own worker has said goodbye, or was told to stop: its thread ends.
            self.local = None;
            result
        })
    }

    /// [`Master::render`] on the workers.
    #[allow(clippy::too_many_arguments)]
    fn farm(
        &mut self,
        scene: &Scene,
        plan: &ScenePlan,
        importance: Option<&ImportanceMap>,
        budget: &SampleBudget,
        samples: Range<u32>,
        options: &RenderOptions,
        cache: Option<&IrradianceCache>,
    ) -> Result<(Rendered, FarmStats), FarmError> {
        let (w, h) = options.image_size(scene);
        let start = Instant::now();
        let tiles = render::tiles_of(plan, importance, budget, &samples, (w, h), options);
        let cost = render::predicted_cost(
            plan,
            importance,
            budget,
            &samples,
            w,
            h,
            options.sample_cost.as_deref(),
        );
        let predicted: Vec<f64> = tiles
            .iter()
            .map(|&(x, y, tw, th)| {
                (y..y + th)
                    .map(|j| {
                        cost[(j * w + x) as usize..(j * w + x + tw) as usize]
                            .iter()
                            .sum::<f64>()
                    })
                    .sum()
            })
            .collect();
        // Most expensive first: the tiles that finish last are then the cheapest, and the
        // workers run out of work together.
        let mut order: Vec<u32> = (0..tiles.len() as u32).collect();
        order.sort_by(|&a, &b| predicted[b as usize].total_cmp(&predicted[a as usize]));
        let job = Job {
            width: w,
            height: h,
            importance: importance.is_some(),
            budget: match budget {
                SampleBudget::Uniform(k) => BudgetKind::Uniform(*k),
                SampleBudget::PerPixel(_) => BudgetKind::PerPixel,
                SampleBudget::Ranges(_) => BudgetKind::Ranges,
            },
            samples: samples.clone(),
            tiles: tiles.clone(),
            cache: cache.map(IrradianceCache::shared),
        };
        let job = encode(&ToWorker::Job(job));
        for rank in 1..=self.threads.len() {
            self.send(rank, &job)?;
        }
        let mut films: Vec<Option<Film>> = vec![None; tiles.len()];
        let mut owner: Vec<Option<usize>> = vec![None; tiles.len()];
        let mut stats = FarmStats {
            ranks: self.link.size(),
            job_bytes: job.len() as u64,
            ..FarmStats::default()
        };
        let mut worker_stats: Vec<WorkerStats> = (1..=self.threads.len())
            .map(|from| WorkerStats {
                rank: self.rank_of(from),
                threads: self.threads[from - 1],
                ..WorkerStats::default()
            })
            .collect();
        let mut trace = TraceStats::default();
        let mut plan_stats = PlanStats::default();
        let mut in_flight: Vec<Vec<u32>> = vec![Vec::new(); self.threads.len()];
        // Requests held back: a worker queues tiles beyond its threads only as deep as there
        // are tiles left per thread of the farm, so that near the end tiles go to free
        // threads, not into queues while other workers run out.
        let mut held = vec![0usize; self.threads.len()];
        let all_threads: usize = self.threads.iter().map(|&t| t as usize).sum();
        let threads = self.threads.clone();
        let total = order.len();
        let queue_ahead = |next: usize, in_flight: usize, from: usize| {
            let depth = PREFETCH.min((total - next) / all_threads.max(1));
            in_flight < threads[from - 1] as usize + depth
        };
        let mut order_bytes = vec![0u64; tiles.len()];
        let (mut next, mut back) = (0usize, 0usize);
        let no_more = encode(&ToWorker::NoMore);
        while back < tiles.len() {
            let (from, message, size) = self.next_sized()?;
            match message {
                ToMaster::Want => {
                    if next == order.len() {
                        self.send(from, &no_more)?;
                    } else {
                        held[from - 1] += 1;
                    }
                }
                ToMaster::Done(done) => {
                    let i = done.tile as usize;
                    let Some(&(x, y, tw, th)) = tiles.get(i) else {
                        return Err(protocol(
                            self.rank_of(from),
                            "a result for a tile that does not exist",
                        ));
                    };
                    if owner[i] != Some(from) || films[i].is_some() {
                        return Err(protocol(
                            self.rank_of(from),
                            "a result for a tile it was not given",
                        ));
                    }
                    if done.sums.len() != (tw * th) as usize {
                        return Err(protocol(
                            self.rank_of(from),
                            "a tile result of the wrong size",
                        ));
                    }
                    let result_bytes = size;
                    trace.add(done.stats);
                    plan_stats.add(&done.plan_stats);
                    let ws = &mut worker_stats[from - 1];
                    ws.tiles += 1;
                    ws.busy_seconds += done.seconds;
                    stats.tiles.push(TileStats {
                        index: done.tile,
                        rect: (x, y, tw, th),
                        rank: self.rank_of(from),
                        started: done.started,
                        seconds: done.seconds,
                        predicted: predicted[i],
                        rays: done.stats.rays + done.stats.shadow_rays,
                        result_bytes,
                        order_bytes: order_bytes[i],
                    });
                    let mut film = Film::new(w, x, y, tw, th);
                    film.sums = done.sums;
                    films[i] = Some(film);
                    back += 1;
                    in_flight[from - 1].retain(|&t| t as usize != i);
                    if let Some(progress) = &options.progress {
                        progress(render::Tiles {
                            done: back as u64,
                            total: tiles.len() as u64,
                        });
                    }
                }
                ToMaster::Failed { tile, message } => {
                    let rect = tiles.get(tile as usize).copied().unwrap_or((0, 0, 0, 0));
                    return Err(FarmError::Tile {
                        rank: self.rank_of(from),
                        tile,
                        rect,
                        message,
                    });
                }
                other => {
                    return Err(protocol(
                        self.rank_of(from),
                        &format!("{} during the render", name_of(&other)),
                    ));
                }
            }
            // Answer the worker's requests that its queue has room for: a new request, or
            // one held back until a tile of its came back.
            while held[from - 1] > 0
                && next < order.len()
                && queue_ahead(next, in_flight[from - 1].len(), from)
            {
                held[from - 1] -= 1;
                let t = order[next];
                next += 1;
                owner[t as usize] = Some(from);
                in_flight[from - 1].push(t);
                let order = order_of(t, tiles[t as usize], w, importance, budget);
                let order = encode(&ToWorker::Tile(order));
                order_bytes[t as usize] = order.len() as u64;
                self.send(from, &order)?;
            }
            say_in_flight(&in_flight, &tiles, self.remote);
        }
        stats.render_seconds = start.elapsed().as_secs_f64();
        crate::output::say_on_interrupt(None);
        let mut handed = vec![0; tiles.len()];
        for (k, &t) in order.iter().enumerate() {
            handed[t as usize] = k;
        }
        stats.tiles.sort_by_key(|t| handed[t.index as usize]);
        // Every tile is back; the last Wants may still be on their way, answered as they come.
        let finish = encode(&ToWorker::Finish);
        for rank in 1..=self.threads.len() {
            self.send(rank, &finish)?;
        }
        self.finished = true;
        let mut byes = 0;
        while byes < self.threads.len() {
            let (from, message) = self.next()?;
            match message {
                ToMaster::Want => {}
                ToMaster::Bye { wall, busy } => {
                    let ws = &mut worker_stats[from - 1];
                    ws.wall_seconds = wall;
                    ws.busy_seconds = busy;
                    ws.idle_seconds = (f64::from(ws.threads) * wall - busy).max(0.0);
                    byes += 1;
                }
                other => {
                    return Err(protocol(
                        self.rank_of(from),
                        &format!("{} after the render", name_of(&other)),
                    ));
                }
            }
        }
        for (ws, &(sent, received)) in worker_stats.iter_mut().zip(&self.bytes) {
            ws.bytes_received = sent;
            ws.bytes_sent = received;
        }
        stats.bytes_sent = self.bytes.iter().map(|(s, r)| s + r).sum();
        let busy: Vec<f64> = worker_stats.iter().map(|w| w.busy_seconds).collect();
        let mean = busy.iter().sum::<f64>() / busy.len() as f64;
        stats.load_balance = if mean > 0.0 {
            busy.iter().copied().fold(0.0, f64::max) / mean
        } else {
            1.0
        };
        stats.workers = worker_stats;
        let mut image = Image::new(w as usize, h as usize);
        for film in films.iter().flatten() {
            film.resolve_counted(&mut image, |pixel| {
                f64::from(budget.rendered(pixel, &samples).max(1))
            });
        }
        let rendered = Rendered {
            image,
            stats: trace,
            plan_stats,
            seconds: stats.render_seconds,
        };
        Ok((rendered, stats))
    }
}

impl<L: Link> Drop for Master<L> {
    fn drop(&mut self) {
        crate::output::say_on_interrupt(None);
        if !self.finished {
            let abort = encode(&ToWorker::Abort(self.abort_code));
            for rank in 1..=self.remote {
                // A worker that cannot be told has failed already; the master reports the
                // first failure, not this one.
                let _ = self.link.send(rank, &abort);
            }
        }
    }
}

/// Tells the interruption handler which tiles the farm is waiting for: when `mpirun` stops
/// the master because a worker died, the line names the tiles that worker had.
fn say_in_flight(in_flight: &[Vec<u32>], tiles: &[Rect], remote: usize) {
    let ranks: Vec<String> = in_flight
        .iter()
        .enumerate()
        .filter(|(_, t)| !t.is_empty())
        .map(|(i, t)| {
            let list: Vec<String> = t
                .iter()
                .map(|&t| {
                    let (x, y, w, h) = tiles[t as usize];
                    format!("tile {t} ({w}x{h} at ({x}, {y}))")
                })
                .collect();
            let rank = if i < remote { i + 1 } else { MASTER };
            format!("rank {rank} had {}", list.join(", "))
        })
        .collect();
    crate::output::say_on_interrupt(Some(format!(
        "the farm was waiting for tiles: {}",
        ranks.join("; ")
    )));
}

fn protocol(rank: usize, message: &str) -> FarmError {
    FarmError::Protocol {
        rank,
        message: message.to_string(),
    }
}

fn name_of(m: &ToMaster) -> &'static str {
    match m {
        ToMaster::Hello(_) => "a hello",
        ToMaster::Want => "a request",
        ToMaster::Done(_) => "a tile",
        ToMaster::Failed { .. } => "a failure",
        ToMaster::Bye { .. } => "a goodbye",
    }
}

/// Tiles a worker asks for beyond one per thread.
pub const PREFETCH: usize = 1;

/// How a worker's service ended without error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Served {
    /// Every tile was rendered; the master has the image.
    Finished,
    /// There was no job: the master failed before rendering, or rendered alone.
    NoJob,
}

/// A worker: says hello with `inputs` (the hash of its inputs, or why it has none), then
/// renders the tiles the master hands out on `threads` threads, each tile with
/// `render_tile(job, rect)`, until the master says the render is finished. A panic in a
/// tile's render is caught and reported to the master as that tile's failure. Returns
/// [`FarmError::Aborted`] with the master's exit code when the master stops the farm.
pub fn serve<L: Link>(
    mut link: L,
    inputs: Result<u64, String>,
    threads: usize,
    render_tile: &(dyn Fn(&mut Work, Rect) -> Result<RenderedTile, String> + Sync),
) -> Result<Served, FarmError> {
    let threads = threads.max(1);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let hello = inputs.map(|h| Hello {
        inputs: h,
        threads: threads as u32,
        cores: cores as u32,
    });
    let had_inputs = hello.is_ok();
    tell(&mut link, &encode(&ToMaster::Hello(hello)))?;
    let job = match next_order(&mut link)? {
        ToWorker::Job(job) if had_inputs => job,
        ToWorker::Abort(code) => return Err(FarmError::Aborted(code)),
        ToWorker::Finish => return Ok(Served::NoJob),
        _ => return Err(protocol(MASTER, "expected the job")),
    };
    let started = Instant::now();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| FarmError::Link(LinkError(format!("no render threads: {e}"))))?;
    let (results, finished) = mpsc::channel::<(u32, Result<TileDone, String>)>();
    let want = encode(&ToMaster::Want);
    let mut busy = 0.0;
    let job = &job;
    // Full-size works, one per tile in flight, reused: a tile fills its part.
    let spare: std::sync::Mutex<Vec<Work>> = std::sync::Mutex::new(Vec::new());
    let spare = &spare;
    pool.in_place_scope(|scope| -> Result<Served, FarmError> {
        // One tile per thread and PREFETCH queued behind them: a thread that finishes starts
        // a queued tile at once instead of waiting a round trip to the master for its next.
        // Deeper queues undo the most-expensive-first order where tiles per thread are few
        // (a queue's tiles cannot move to a thread that runs out).
        for _ in 0..threads + PREFETCH {
            tell(&mut link, &want)?;
        }
        let mut asking = true;
        let mut pause = Duration::from_micros(20);
        let mut ready = None;
        loop {
            let mut idle = true;
            while let Some((tile, result)) = ready.take().or_else(|| finished.try_recv().ok()) {
                idle = false;
                match result {
                    Ok(done) => {
                        busy += done.seconds;
                        tell(&mut link, &encode(&ToMaster::Done(done)))?;
                        if asking {
                            tell(&mut link, &want)?;
                        }
                    }
                    Err(message) => {
                        tell(&mut link, &encode(&ToMaster::Failed { tile, message }))?;
                        // The master answers a failure with an abort.
                        asking = false;
                    }
                }
            }
            if let Some((from, bytes)) = link.try_receive()? {
                idle = false;
                if from != MASTER {
                    return Err(protocol(
                        from,
                        "a message from a rank that is not the master",
                    ));
                }
                match decode::<ToWorker>(&bytes, from)? {
                    ToWorker::Tile(order) => {
                        let t = order.index;
                        let Some(&rect) = job.tiles.get(t as usize) else {
                            return Err(protocol(MASTER, "a tile that does not exist"));
                        };
                        let results = results.clone();
                        scope.spawn(move |_| {
                            let taken = spare.lock().unwrap_or_else(|e| e.into_inner()).pop();
                            let mut work = taken.unwrap_or_else(|| job.blank());
                            let result = work.fill(rect, &order, job.width).and_then(|()| {
                                render_one(&mut work, t, rect, started, render_tile)
                            });
                            spare.lock().unwrap_or_else(|e| e.into_inner()).push(work);
                            // The receiver lives until the scope ends.
                            let _ = results.send((t, result));
                        });
                    }
                    ToWorker::NoMore => asking = false,
                    ToWorker::Finish => {
                        let bye = ToMaster::Bye {
                            wall: started.elapsed().as_secs_f64(),
                            busy,
                        };
                        tell(&mut link, &encode(&bye))?;
                        return Ok(Served::Finished);
                    }
                    ToWorker::Abort(code) => return Err(FarmError::Aborted(code)),
                    ToWorker::Job(_) => return Err(protocol(MASTER, "a second job")),
                }
            }
            if idle {
                // Wakes as soon as a tile is done; the master's messages wait at most `pause`.
                ready = finished.recv_timeout(pause).ok();
                pause = (pause * 2).min(WORKER_PAUSE);
            } else {
                pause = Duration::from_micros(20);
            }
        }
    })
}

/// Sends `message` to the master. A master that has stopped the farm may be gone before a
/// worker reads its abort: a failed send is then that abort, not a link failure.
fn tell(link: &mut dyn Link, message: &[u8]) -> Result<(), FarmError> {
    let Err(e) = link.send(MASTER, message) else {
        return Ok(());
    };
    while let Ok(Some((from, bytes))) = link.try_receive() {
        if from == MASTER {
            if let Ok(ToWorker::Abort(code)) = postcard::from_bytes(&bytes) {
                return Err(FarmError::Aborted(code));
            }
        }
    }
    Err(FarmError::Link(e))
}

/// One tile on a worker thread, its panic caught as an error.
fn render_one(
    job: &mut Work,
    tile: u32,
    rect: Rect,
    arrived: Instant,
    render_tile: &(dyn Fn(&mut Work, Rect) -> Result<RenderedTile, String> + Sync),
) -> Result<TileDone, String> {
    let start = Instant::now();
    let out = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| render_tile(job, rect)))
        .map_err(|panic| {
        let text = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        format!("panicked: {text}")
    })??;
    Ok(TileDone {
        tile,
        sums: out.film.sums,
        stats: out.stats,
        plan_stats: out.plan_stats,
        started: start.duration_since(arrived).as_secs_f64(),
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn next_order(link: &mut dyn Link) -> Result<ToWorker, FarmError> {
    let (from, bytes) = receive(link)?;
    if from != MASTER {
        return Err(protocol(
            from,
            "a message from a rank that is not the master",
        ));
    }
    decode(&bytes, from)
}

/// A worker's tile renderer for `scene` and `plan` with `options`:
/// [`render::render_rect`] of the job's map, budget and samples, through the job's
/// irradiance cache if it has one.
pub fn tile_renderer<'a>(
    scene: &'a Scene,
    plan: &'a ScenePlan,
    options: &'a RenderOptions,
) -> impl Fn(&mut Work, Rect) -> Result<RenderedTile, String> + Sync + 'a {
    move |job: &mut Work, rect: Rect| {
        let result = match &mut job.cache {
            None => render::render_rect(
                scene,
                plan,
                job.importance.as_ref(),
                &job.budget,
                job.samples.clone(),
                rect,
                options,
            ),
            Some(cache) => {
                cache.set_pixels(plan, rect, job.importance.as_ref());
                crate::irradiance::render_rect_cached(
                    scene,
                    plan,
                    job.importance.as_ref(),
                    &job.budget,
                    job.samples.clone(),
                    rect,
                    options,
                    cache,
                )
            }
        };
        result.map_err(|e| e.to_string())
    }
}
