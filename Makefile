# Thin wrapper: install missing Debian packages, configure, build, then run or test.
PKGS := cmake g++ make libeigen3-dev libvtk9-dev libnanoflann-dev doctest-dev \
        libtomlplusplus-dev libcli11-dev nlohmann-json3-dev libfmt-dev
BUILD ?= build
JOBS ?= $(shell nproc)
MAIN_SCENE ?= input/fatigue_paper.toml

VIZ_PKGS := python3-numpy python3-matplotlib python3-vtk9

.PHONY: deps build run test figures viz-deps scenes clean
deps:
	@missing=$$(for p in $(PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	fi

build: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DPDF_WERROR=ON >/dev/null
	cmake --build $(BUILD) -j $(JOBS)

run: build
	$(BUILD)/pdfatigue run $(MAIN_SCENE) --out out/main

test: build
	ctest --test-dir $(BUILD) --output-on-failure

# After `make run` and a calibration in out/calibration (and, for rate_prediction.png,
# perf/fatigue_fit.sh): the figures into viz/gallery.
viz-deps:
	@missing=$$(for p in $(VIZ_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  echo "installing: $$missing"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing; \
	fi

figures: viz-deps
	viz/figures --fatigue out/main --calibration out/calibration --out viz/gallery $(if $(wildcard perf/results/run_time_vs_error.csv),--perf perf/results/run_time_vs_error.csv) $(if $(wildcard out/fatigue_fit/default/fatigue_fit.json),--fit out/fatigue_fit/default --predictions perf/results/predictions.csv)

# The scenes beyond the paper's sheet (docs/scenes.md): every scene run (perf/scenes.sh), its
# figures, and one ParaView screenshot per scene (viz/pvpython installs ParaView privately).
SCENES := inclined_notch_30 inclined_notch_45 centre_crack offset_notches notch_and_hole blocks_high_low blocks_low_high
scenes: build viz-deps
	perf/scenes.sh
	viz/figures --scenes out/scenes --out viz/gallery
	for s in $(SCENES); do viz/pvpython viz/open_damage.py out/scenes/$$s/damage.pvd --screenshot viz/gallery/paraview_$$s.png --size 1600 700 || exit 1; done

clean:
	rm -rf $(BUILD) out
