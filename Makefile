# The two commands of the README. Both set up what is missing first (Debian libraries for the
# off-screen renderer, the .venv, the package), then run.
.PHONY: demo test lint renders bootstrap

bootstrap:
	@bash scripts/bootstrap.sh

# Main job: the 2025 tuna cage at 0.4 m/s to its steady shape, result files and renders.
demo: bootstrap
	.venv/bin/taichi-cage run scenes/tuna_cage.yaml --out runs/demo --render

# Test suite (physics checks; a few minutes on 2 cores).
test: bootstrap
	.venv/bin/pytest -q

lint: bootstrap
	.venv/bin/ruff check .
