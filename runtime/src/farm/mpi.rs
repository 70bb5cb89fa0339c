//! The farm's link over MPI (the `mpi` feature): one process per rank, as `mpirun` starts
//! them, on one machine or many. Only the thread that made the link calls MPI (the render
//! threads never do), so the link asks for MPI's "funneled" threading.
//!
//! A standard send of a large message may wait until the receiver takes it (MPI's
//! rendezvous protocol), and the farm's two ends send whenever they like: a master handing a
//! worker a large tile while that worker returns a large result would each wait for the
//! other for ever. So a send here is an immediate send that, until it completes, takes in
//! whatever arrives and keeps it for [`Link::try_receive`]: a send never waits on a peer that
//! is itself sending.

use std::collections::VecDeque;

use mpi::Threading;
use mpi::environment::Universe;
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};

use super::{Link, LinkError};

/// This process's end of a farm over MPI's world communicator. Dropping it finalises MPI.
pub struct MpiLink {
    world: SimpleCommunicator,
    /// Messages that arrived while a send was in progress, in arrival order.
    arrived: VecDeque<(usize, Vec<u8>)>,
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
            arrived: VecDeque::new(),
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
        let world = &self.world;
        let arrived = &mut self.arrived;
        mpi::request::scope(|scope| {
            let mut request = world
                .process_at_rank(to as i32)
                .immediate_send(scope, message);
            loop {
                match request.test() {
                    Ok(_) => break,
                    Err(pending) => request = pending,
                }
                match receive_one(world) {
                    Some(m) => arrived.push_back(m),
                    None => std::thread::yield_now(),
                }
            }
        });
        Ok(())
    }

    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>, LinkError> {
        Ok(self
            .arrived
            .pop_front()
            .or_else(|| receive_one(&self.world)))
    }
}

/// The next message that has arrived from any rank, if one has.
fn receive_one(world: &SimpleCommunicator) -> Option<(usize, Vec<u8>)> {
    world.any_process().immediate_matched_probe().map(|probed| {
        let (bytes, status) = probed.matched_receive_vec::<u8>();
        (status.source_rank() as usize, bytes)
    })
}
