//! Ghost-cell exchange: one routine for every field, of any width per cell.
//!
//! Ghost cells are sorted by global id, and ownership is contiguous, so the ghosts a
//! rank receives from one peer form one contiguous slot range. The cells it sends to a
//! peer are its owned cells that share a face with that peer's cells, in increasing
//! global id: exactly the peer's ghost order, so no ids travel with the data.

use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

const TAG: i32 = 4171;

/// What one rank exchanges with one neighbouring rank.
#[derive(Debug, Clone)]
pub struct HaloPeer {
    /// The neighbouring rank.
    pub rank: i32,
    /// Local owned cells whose values the peer needs, in increasing global id.
    pub send: Vec<usize>,
    /// First local ghost slot filled by the peer.
    pub recv_start: usize,
    /// Number of ghost slots filled by the peer.
    pub recv_len: usize,
}

/// The ghost exchange plan of one rank.
#[derive(Debug, Clone, Default)]
pub struct Halo {
    /// Neighbouring ranks, in increasing rank.
    pub peers: Vec<HaloPeer>,
}

impl Halo {
    /// Builds the plan from the local interior faces (`owner`, `neighbour` in local ids).
    pub fn build(
        rank: usize,
        rank_starts: &[usize],
        ghost_global: &[usize],
        n_owned: usize,
        owner: &[usize],
        neighbour: &[usize],
        global_id: impl Fn(usize) -> usize,
    ) -> Halo {
        let rank_of = |g: usize| rank_starts.partition_point(|&s| s <= g) - 1;
        let size = rank_starts.len() - 1;
        let mut send: Vec<Vec<usize>> = vec![Vec::new(); size];
        for (&a, &b) in owner.iter().zip(neighbour) {
            let (mine, ghost) = match (a < n_owned, b < n_owned) {
                (true, false) => (a, b),
                (false, true) => (b, a),
                _ => continue,
            };
            send[rank_of(global_id(ghost))].push(mine);
        }
        let mut peers = Vec::new();
        for (q, mut list) in send.into_iter().enumerate() {
            if q == rank {
                continue;
            }
            list.sort_unstable_by_key(|&c| global_id(c));
            list.dedup();
            let lo = ghost_global.partition_point(|&g| g < rank_starts[q]);
            let hi = ghost_global.partition_point(|&g| g < rank_starts[q + 1]);
            if list.is_empty() && hi == lo {
                continue;
            }
            peers.push(HaloPeer {
                rank: q as i32,
                send: list,
                recv_start: n_owned + lo,
                recv_len: hi - lo,
            });
        }
        Halo { peers }
    }

    /// Fills the ghost entries of `data` (`ncomp` values per cell, cell-major) from
    /// their owners.
    pub fn exchange(&self, comm: &SimpleCommunicator, data: &mut [f64], ncomp: usize) {
        if self.peers.is_empty() {
            return;
        }
        let send: Vec<Vec<f64>> = self
            .peers
            .iter()
            .map(|p| {
                let mut buf = Vec::with_capacity(p.send.len() * ncomp);
                for &c in &p.send {
                    buf.extend_from_slice(&data[c * ncomp..(c + 1) * ncomp]);
                }
                buf
            })
            .collect();
        let mut recv: Vec<Vec<f64>> = self
            .peers
            .iter()
            .map(|p| vec![0.0; p.recv_len * ncomp])
            .collect();
        mpi::request::scope(|scope| {
            let mut requests = Vec::with_capacity(2 * self.peers.len());
            for (p, buf) in self.peers.iter().zip(recv.iter_mut()) {
                requests.push(
                    comm.process_at_rank(p.rank)
                        .immediate_receive_into_with_tag(scope, &mut buf[..], TAG),
                );
            }
            for (p, buf) in self.peers.iter().zip(send.iter()) {
                requests.push(comm.process_at_rank(p.rank).immediate_send_with_tag(
                    scope,
                    &buf[..],
                    TAG,
                ));
            }
            for r in requests {
                r.wait();
            }
        });
        for (p, buf) in self.peers.iter().zip(recv) {
            let lo = p.recv_start * ncomp;
            data[lo..lo + buf.len()].copy_from_slice(&buf);
        }
    }

    /// Number of ranks this rank exchanges with.
    pub fn n_peers(&self) -> usize {
        self.peers.len()
    }
}
