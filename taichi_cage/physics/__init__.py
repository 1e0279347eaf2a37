"""The Taichi part: fields, force kernels, integrators' kernels, the volume kernel."""
