"""Outputs of a run: VTK snapshots and off-screen renders."""
