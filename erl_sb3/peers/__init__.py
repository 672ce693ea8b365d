"""Peers run by their own code beside MERL: BenchMARL's learners on a VMAS task
(:mod:`erl_sb3.peers.benchmarl`), into run directories that the experiment runner and the report
read as they read MERL's."""

from erl_sb3.peers.benchmarl import PEER_KEYS, PEER_RECORD, PEERS, check_peer, peer_checkpoint, train_peer

__all__ = ["PEERS", "PEER_KEYS", "PEER_RECORD", "check_peer", "peer_checkpoint", "train_peer"]
