//! `crex render --mpi`: the render farm of [`crex_runtime::farm`] over MPI. Every rank runs
//! the same command; rank 0 is the master (the importance map, the tiles, the image and
//! every output file), the others are workers that load the scene and crex themselves,
//! agree with the master on them (a hash), and render the tiles they are handed. A worker
//! prints nothing and exits 0 when the master stops the farm: the master reports what went
//! wrong, and `mpirun` returns the master's exit code.

use crate::{CliError, EXIT_OK};
use crex_runtime::farm::{self, FarmError, FarmStats, Link, Master, Served};
use std::path::PathBuf;

#[derive(clap::Args, Debug, Clone)]
pub struct FarmArgs {
    /// Render on a farm of MPI ranks: `mpirun -np N crex render … --mpi`. Rank 0 makes the
    /// importance map and hands out the tiles of `--tiles` on demand, most expensive first;
    /// every other rank renders them on its `--threads`. The image is the single-process
    /// image bit for bit (with `--irradiance-cache`, the master builds the cache and every
    /// worker receives its records). Needs a build with `--features mpi`; not with `--osd` or
    /// `--time-budget`.
    #[arg(long)]
    pub mpi: bool,
    /// The farm's measurements as JSON: per worker its tiles, busy and idle thread-seconds
    /// and bytes; per tile its rank, seconds and predicted cost; the load balance (the
    /// busiest worker's busy time over the mean).
    #[arg(long, value_name = "FILE", requires = "mpi")]
    pub stats: Option<PathBuf>,
    /// Threads on which rank 0 renders tiles too, besides making the map and handing out
    /// tiles (as one more worker, rank 0 in `--stats`); 0, the default, leaves the master's
    /// cores to its messages. On a machine shared with a worker rank, the master then uses
    /// the cores the worker leaves it.
    #[arg(long, value_name = "N", default_value_t = 0, requires = "mpi")]
    pub master_threads: usize,
}

/// How to get a binary with the farm.
#[cfg(not(feature = "mpi"))]
const BUILD_HINT: &str = "--mpi: this crex was built without MPI; build it with `cargo build --release -p crex-cli --features mpi` (needs an MPI library and libclang, e.g. `apt-get install libopenmpi-dev openmpi-bin libclang-dev`) and run it under `mpirun`";

/// The master's end of the farm.
pub type FarmMaster = Master<Box<dyn Link>>;

/// This process's part in a render. A build without MPI is always `Alone`.
#[cfg_attr(not(feature = "mpi"), allow(dead_code))]
pub enum Role {
    /// No farm.
    Alone,
    /// Rank 0 of a farm.
    Master(FarmMaster),
    /// Any other rank.
    Worker(Box<dyn Link>),
}

/// Joins the farm if `--mpi` asks for one (initialising MPI).
pub fn join(args: &FarmArgs) -> Result<Role, CliError> {
    if !args.mpi {
        return Ok(Role::Alone);
    }
    join_mpi(args)
}

#[cfg(feature = "mpi")]
fn join_mpi(args: &FarmArgs) -> Result<Role, CliError> {
    let link = farm::mpi::MpiLink::init().map_err(|e| CliError::usage(format!("--mpi: {e}")))?;
    Ok(if link.rank() == farm::MASTER {
        let link: Box<dyn Link> = Box::new(link);
        Role::Master(Master::new(link).with_own_threads(args.master_threads))
    } else {
        Role::Worker(Box::new(link))
    })
}

#[cfg(not(feature = "mpi"))]
fn join_mpi(_: &FarmArgs) -> Result<Role, CliError> {
    Err(CliError::usage(BUILD_HINT.into()))
}

/// A farm's failure as the master reports it (exit 2: the run failed, not the input's
/// syntax).
pub fn error(e: FarmError) -> CliError {
    CliError::usage(format!("--mpi: {e}"))
}

/// A worker's whole run: its inputs (or why it has none), then the tiles it is handed.
pub fn work(
    link: Box<dyn Link>,
    inputs: Result<
        (
            crex_runtime::Scene,
            crex_runtime::ScenePlan,
            crex_runtime::RenderOptions,
        ),
        CliError,
    >,
    threads: usize,
) -> Result<u8, CliError> {
    let rank = link.rank();
    let served = match &inputs {
        Ok((scene, plan, options)) => {
            let hash = farm::inputs_hash(scene, plan, options);
            farm::serve(
                link,
                Ok(hash),
                threads,
                &farm::tile_renderer(scene, plan, options),
            )
        }
        Err(e) => farm::serve(link, Err(e.to_string()), threads, &|_, _| {
            Err("a worker without inputs was handed a tile".into())
        }),
    };
    match served {
        Ok(Served::Finished | Served::NoJob) | Err(FarmError::Aborted(_)) => Ok(EXIT_OK),
        Err(e) => Err(CliError::usage(format!("--mpi rank {rank}: {e}"))),
    }
}

/// The summary line of a farm render.
pub fn summary(stats: &FarmStats) -> String {
    if stats.workers.is_empty() {
        return "farm: 1 rank, rendered by the master alone".into();
    }
    let threads: u32 = stats.workers.iter().map(|w| w.threads).sum();
    let tiles: Vec<String> = stats
        .workers
        .iter()
        .map(|w| format!("{}", w.tiles))
        .collect();
    format!(
        "farm: {} workers ({threads} threads), tiles per worker {}, load balance {:.3} (max/mean busy), {:.1} MB sent",
        stats.workers.len(),
        tiles.join("/"),
        stats.load_balance,
        stats.bytes_sent as f64 / 1e6
    )
}
