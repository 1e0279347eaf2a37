"""The Taichi part: fields, force kernels, integrators' kernels, the volume kernel.

Taichi's front end is made cheaper before any of it loads (:mod:`.taichi_front_end`)."""

from . import taichi_front_end

taichi_front_end.install()
