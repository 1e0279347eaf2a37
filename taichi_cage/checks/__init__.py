"""Checks before a run, above the builders and the solvers they ask (numpy only, no Taichi):
:mod:`.limits`, a scene's sizes against ``scene.limits`` and a built model's time step."""
