//! A farm's links between threads of one process: every rank a thread, messages over
//! channels. The same master and workers as over MPI, for tests and for trying a farm's
//! behaviour on one machine.

use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

use super::{Link, LinkError};

/// One rank's end of an in-process farm.
pub struct LocalLink {
    rank: usize,
    to: Vec<Sender<(usize, Vec<u8>)>>,
    inbox: Receiver<(usize, Vec<u8>)>,
}

/// The links of a farm of `ranks` ranks, rank 0 first.
pub fn links(ranks: usize) -> Vec<LocalLink> {
    let (senders, inboxes): (Vec<_>, Vec<_>) = (0..ranks).map(|_| channel()).unzip();
    inboxes
        .into_iter()
        .enumerate()
        .map(|(rank, inbox)| LocalLink {
            rank,
            to: senders.clone(),
            inbox,
        })
        .collect()
}

impl Link for LocalLink {
    fn rank(&self) -> usize {
        self.rank
    }

    fn size(&self) -> usize {
        self.to.len()
    }

    fn send(&mut self, to: usize, message: &[u8]) -> Result<(), LinkError> {
        let Some(sender) = self.to.get(to) else {
            return Err(LinkError(format!(
                "no rank {to} in a farm of {}",
                self.to.len()
            )));
        };
        sender
            .send((self.rank, message.to_vec()))
            .map_err(|_| LinkError(format!("rank {to} has left the farm")))
    }

    fn try_receive(&mut self) -> Result<Option<(usize, Vec<u8>)>, LinkError> {
        match self.inbox.try_recv() {
            Ok(m) => Ok(Some(m)),
            Err(TryRecvError::Empty) => Ok(None),
            Err(TryRecvError::Disconnected) => Err(LinkError("every other rank has left".into())),
        }
    }
}
