//! The farm's link over MPI (the `mpi` feature): one process per rank, as `mpirun` starts
//! them, on one machine or many. Only the thread that made the link calls MPI (the render
//! threads never do), so the link asks for MPI's "funneled" threading.

use mpi::Threading;
use mpi::environment::Universe;
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};

use super::{Link, LinkError};

/// This process's end of a farm over MPI's world communicator. Dropping it finalises MPI.
pub struct MpiLink {
    world: SimpleCommunicator,
    // Finalises MPI when dropped, after the communicator.
    _universe: Universe,
}

impl MpiLink {
    /// Initialises MPI (once per process): under `mpirun` the world of its ranks, started
    /// directly a world of one.
    pub fn init() -> Result<MpiLink, LinkError> {
        let (universe, threading) = mpi::initialize_with_threading(Threading::Funneled)
            .ok_or_else(|| LinkError("MPI is already initialised in this process".into()))?;
        if threading < Threading::Funneled {
            return Err(LinkError(format!(
                "the MPI library offers {threading:?} threading; the farm needs Funneled (one thread calls MPI while others render)"
            )));
        }
        Ok(MpiLink {
            world: universe.world(),
            _universe: universe,
        })
    }

    /// The name of the machine this rank runs on.
    pub fn processor_name(&self) -> String {
        mpi::environment::processor_name().unwrap_or_else(|_| "an unnamed processor".into())
    }
}

impl Link for MpiLink {
    fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    fn size(&self) -> usize {
        self.world.size() as usize
    }

    fn send(&mut self, to: usize, message: &[u8]) -> Result<(), LinkError> {
        if to >= self.size() {
            return Err(LinkError(format!(
                "no rank {to} in a farm of {}",
                self.size()
            )));
        }
        // MPI's default error handler aborts the job on a failed send: there is no error to
        // return here, and `mpirun` reports the rank.
        self.world.process_at_rank(to as i32).send(message);
        Ok(())
    }

    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>, LinkError> {
        Ok(self
            .world
            .any_process()
            .immediate_matched_probe()
            .map(|probed| {
                let (bytes, status) = probed.matched_receive_vec::<u8>();
                (status.source_rank() as usize, bytes)
            }))
    }
}
