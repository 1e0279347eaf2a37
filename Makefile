# The two commands of the README. Both set up what is missing first (Debian libraries for the
# off-screen renderer, the .venv, the package), then run.
.PHONY: demo test validate lint renders egg-renders example-renders bootstrap

bootstrap:
	@bash scripts/bootstrap.sh

# Main job: the 2025 tuna cage at 0.4 m/s to its steady shape, result files and renders.
demo: bootstrap
	.venv/bin/taichi-cage run scenes/tuna_cage.yaml --out runs/demo --render

# Test suite (physics checks): one process per core, at most four (pytest-xdist), each test
# file in one process (its module fixtures built once).
test: bootstrap
	.venv/bin/pytest -q -n auto --maxprocesses 4 --dist loadfile

# The published comparisons of docs/validation.md rerun at their stated resolution and asserted
# with the page's own tolerances (002 cage and egg net, 001, 000, 004; tests/test_validation.py).
validate: bootstrap
	.venv/bin/pytest -q -m '' -n auto --maxprocesses 4 tests/test_validation.py

# Example images in renders/ (README, docs/outputs.md): the 002 cage at 0.2 and 0.6 m/s, side and iso views.
renders: bootstrap
	.venv/bin/taichi-cage run scenes/tuna_cage.yaml --out runs/renders_0.2 --set current.speed_m_s=0.2 --quiet
	.venv/bin/taichi-cage run scenes/tuna_cage.yaml --out runs/renders_0.6 --set current.speed_m_s=0.6 --quiet
	.venv/bin/taichi-cage render runs/renders_0.2 runs/renders_0.6 --view side --view iso
	.venv/bin/taichi-cage render runs/renders_0.2 runs/renders_0.6 --overlay --view side
	mkdir -p renders
	cp runs/renders_0.2/renders/final_side.png renders/tuna_cage_0.2_side.png
	cp runs/renders_0.2/renders/final_iso.png renders/tuna_cage_0.2_iso.png
	cp runs/renders_0.6/renders/final_side.png renders/tuna_cage_0.6_side.png
	cp runs/renders_0.6/renders/final_iso.png renders/tuna_cage_0.6_iso.png
	cp runs/renders_0.2/renders/overlay_side.png renders/tuna_cage_0.2_vs_0.6_side.png
	.venv/bin/taichi-cage sweep scenes/sweeps/cage_002_speeds.yaml --out runs/sweep_cage
	.venv/bin/taichi-cage plot runs/sweep_cage
	cp runs/sweep_cage/plots/volume_ratio.png renders/cage_002_volume_ratio.png
	$(MAKE) example-renders
	$(MAKE) egg-renders

# The 40 m example cage (scenes/example_40m_three_lines.yaml): its steady shape, renders and
# history plots for docs/outputs.md.
example-renders: bootstrap
	.venv/bin/taichi-cage run scenes/example_40m_three_lines.yaml --out runs/example_40m --overwrite --quiet
	.venv/bin/taichi-cage render runs/example_40m --view side --view iso
	.venv/bin/taichi-cage plot runs/example_40m
	mkdir -p renders
	cp runs/example_40m/renders/final_side.png renders/example_40m_side.png
	cp runs/example_40m/renders/final_iso.png renders/example_40m_iso.png
	cp runs/example_40m/plots/history.png renders/example_40m_history.png
	cp runs/example_40m/plots/line_tensions.png renders/example_40m_line_tensions.png

# The egg collection net: 002's whole study (45 steady runs, ~20 min on 2 cores, resumable:
# finished runs are kept), then its figures, the Fig. 8 grid and the single-run views.
EGG = runs/sweep_2025/egg_net
egg-renders: bootstrap
	# a run that does not converge is a row with converged = False: carry on to the figures
	-.venv/bin/taichi-cage sweep scenes/sweeps/egg_net_2025.yaml --out runs/sweep_2025
	.venv/bin/taichi-cage plot runs/sweep_2025
	.venv/bin/taichi-cage render runs/sweep_2025 --grid --view side
	.venv/bin/taichi-cage render "$(EGG)/speed_m_s=0.2,sinker_weight_N=0" "$(EGG)/speed_m_s=0.6,sinker_weight_N=0" --view side --view iso
	.venv/bin/taichi-cage render "$(EGG)/speed_m_s=0.6,sinker_weight_N=78.5" runs/sweep_2025/cage_only/speed_m_s=0.6 --overlay --view side
	mkdir -p renders
	cp "$(EGG)/speed_m_s=0.2,sinker_weight_N=0/renders/final_side.png" renders/egg_net_0.2_side.png
	cp "$(EGG)/speed_m_s=0.2,sinker_weight_N=0/renders/final_iso.png" renders/egg_net_0.2_iso.png
	cp "$(EGG)/speed_m_s=0.6,sinker_weight_N=0/renders/final_side.png" renders/egg_net_0.6_side.png
	cp "$(EGG)/speed_m_s=0.6,sinker_weight_N=0/renders/final_iso.png" renders/egg_net_0.6_iso.png
	cp "$(EGG)/speed_m_s=0.6,sinker_weight_N=78.5/renders/overlay_side.png" renders/egg_net_0.6_vs_cage_only_side.png
	cp runs/sweep_2025/renders/grid_egg_net_side.png renders/egg_net_grid_side.png
	for f in volume_ratio volume_ratio_loss egg_net_depth_vs_speed egg_net_depth_vs_sinker egg_net_depth_vs_speed_egg_net_recovering_wake egg_net_depth_vs_sinker_egg_net_recovering_wake; do cp runs/sweep_2025/plots/$$f.png renders/egg_net_$$f.png; done

lint: bootstrap
	.venv/bin/ruff check .
