# ZPT Workbook. Two commands set everything up on a fresh machine:
#   make demo   creates .venv, installs, runs the main job (pose transfer; writes to out/demo/)
#   make test   the test command (unit tests, then every notebook under nbval); .ci/run calls it
# Other targets: make lab (JupyterLab with the course), make student (the course without its solutions),
#   make data, make bench, make eval, make train, make clean,
#   make test-portability (the notebooks under other thread counts and CPU kernels), make tools (the glTF validator),
#   make test-browser (the live 3D in Debian's chromium: notebook 04's panel in JupyterLab, the demo's scene.html).

PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
PIP    := $(PY) -m pip
PROFILE ?= quick

# Headless rendering (REFERENCE.md): pyvista reads these at import time.
export PYVISTA_OFF_SCREEN ?= true
export PYVISTA_JUPYTER_BACKEND ?= static
export VTK_DEFAULT_OPENGL_WINDOW ?= vtkEGLRenderWindow
export ANNY_CACHE_DIR ?= $(CURDIR)/.cache/anny

.PHONY: demo test unit notebooks test-portability test-browser lab student data bench eval train clean tools

$(VENV)/.installed: pyproject.toml tools/jupyterlab/overrides.json
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --upgrade pip
	# torch first, pinned to the CPU build that lies on disk here, so no multi-GB CUDA download
	$(PIP) install "torch==2.13.0"
	$(PIP) install -e ".[dev]"
	# JupyterLab defaults the venv reads: widget callbacks on the kernel's main thread (a subshell thread
	# renders off the thread that owns the 3D view's OpenGL context: VTK errors, a view of noise)
	mkdir -p $(VENV)/share/jupyter/lab/settings
	cp tools/jupyterlab/overrides.json $(VENV)/share/jupyter/lab/settings/overrides.json
	touch $@

$(VENV)/.bench: $(VENV)/.installed
	$(PIP) install -e ".[dev,bench]"
	touch $@

data/$(PROFILE)/manifest.json: $(VENV)/.installed data_gen/build.py
	$(PY) -m data_gen build --profile $(PROFILE) --out data/$(PROFILE)

data: data/$(PROFILE)/manifest.json

# The main job: a real character (the CC0 Knight, never in training) takes its own walk, its rig removed; scored
# against its own skinning beside doing nothing and skinning transfer; out/demo/
demo: $(VENV)/.installed
	$(PY) scripts/demo.py --out out/demo

# The Khronos glTF validator (npm registry, pinned by tools/gltf_validator/package-lock.json): the tests run it
# on every rigged glTF the project writes.
VALIDATOR := tools/gltf_validator/node_modules/.installed
$(VALIDATOR): tools/gltf_validator/package.json tools/gltf_validator/package-lock.json
	cd tools/gltf_validator && npm ci --no-audit --no-fund
	touch $@

tools: $(VALIDATOR)

unit: $(VENV)/.installed $(VALIDATOR) data/quick/manifest.json
	$(PY) -m pytest tests

notebooks: data/quick/manifest.json
	ZPT_PROFILE=quick $(PY) -m pytest --nbval notebooks -p no:cacheprovider

test: unit notebooks

# The notebooks under nbval with 1 and 2 threads and with the portable CPU kernel (ATEN_CPU_CAPABILITY=default
# instead of this CPU's AVX2/AVX-512 one): no compared output may depend on them. Slower than make test (3 runs).
NBVAL := ZPT_PROFILE=quick $(PY) -m pytest --nbval notebooks -p no:cacheprovider -q
test-portability: data/quick/manifest.json
	OMP_NUM_THREADS=1 $(NBVAL)
	OMP_NUM_THREADS=2 $(NBVAL)
	ATEN_CPU_CAPABILITY=default $(NBVAL)

lab: data/$(PROFILE)/manifest.json $(if $(STUDENT),student)
	PYVISTA_OFF_SCREEN=false PYVISTA_JUPYTER_BACKEND=trame $(VENV)/bin/jupyter lab $(if $(STUDENT),student,notebooks)

# The live 3D in a real browser, outside make test (README, The course: "In a real browser"): JupyterLab started as
# make lab starts it, notebook 04's slider panel moved, the page reloaded, the demo's scene.html rendered;
# pictures and result.json in out/browser/. Needs Debian's chromium; playwright drives it (downloads nothing).
test-browser: $(VENV)/.browser out/demo/scene.html
	$(PY) scripts/browser_check.py  # it starts JupyterLab with make lab's settings (browser_check.LAB_ENV)

$(VENV)/.browser: $(VENV)/.installed
	@command -v chromium > /dev/null || { echo "make test-browser needs Debian's chromium: apt-get install chromium"; exit 2; }
	$(PIP) install "playwright>=1.40"
	touch $@

out/demo/scene.html: $(VENV)/.installed
	$(PY) scripts/demo.py --out out/demo

# The student edition: the notebooks without their solutions, in student/ (make lab STUDENT=1 opens it)
student: $(VENV)/.installed
	$(PY) scripts/student.py --out student

bench: $(VENV)/.bench
	$(PY) benchmarks/occupancy.py
	$(PY) benchmarks/shape_fit.py
	$(PY) benchmarks/shape_eval.py
	$(PY) benchmarks/pose_field.py
	$(PY) benchmarks/ttt.py --characters 5 --poses 6
	$(PY) benchmarks/quadruped_parts.py

# The recorded evaluation report (and a picture per real character: benchmarks/results/real_gallery.png) (benchmarks/results/eval.md, .json, .png): every suite, full profile.
# Each case's rows go to benchmarks/results/eval_rows.jsonl as it ends: `make eval EVAL_ARGS=--resume` goes on
# from a run that stopped (the same code and models only).
eval: $(VENV)/.installed
	$(PY) -m zpt_lib.cli eval --profile full $(EVAL_ARGS)
	$(PY) benchmarks/real_gallery.py

# The shipped checkpoints: the two shape decoders (about 25 min each on 2 CPU cores, side by side with
# 1 thread each), then the human and quadruped pose priors (about 3 min each), the quadruped data, shape
# decoder (6,000 steps) and pose field (about 11 + 8 + 12 min), the human pose field (about 1 h, resumable) and the
# ablation's pose field on the no-inverse shape decoder (2000 steps, about 20 min).
train: $(VENV)/.installed
	$(PY) -m data_gen build --profile full --out data/full
	$(PY) -m zpt_lib.cli train shape --profile full --data data/full --out checkpoints/shape_paper_mlp_human.pt --threads 1 & \
	$(PY) -m zpt_lib.cli train shape --profile full --data data/full --out checkpoints/shape_human_no_inverse.pt \
		--no-inverse --threads 1; wait
	# the shipped decoder: the one above fine-tuned with game-like copies and the real training characters
	$(PY) -m zpt_lib.cli train shape --profile full --data data/full --game-copies 2 --real-characters \
		--start-from checkpoints/shape_paper_mlp_human.pt --steps 4000 --out checkpoints/shape_human.pt
	$(PY) -m zpt_lib.cli train prior --profile full --data data/full --out checkpoints/pose_prior_human.pt
	$(PY) -m zpt_lib.cli train prior --category quadruped --profile full --out checkpoints/pose_prior_quadruped.pt
	$(PY) -m data_gen build --profile full --category quadruped --out data/full_quadruped
	$(PY) -m zpt_lib.cli train shape --profile full --data data/full_quadruped --out checkpoints/shape_quadruped.pt
	$(PY) -m zpt_lib.cli train pose --profile full --data data/full_quadruped --out checkpoints/pose_quadruped.pt \
		--steps 2000
	$(PY) -m zpt_lib.cli train pose --profile full --data data/full --out checkpoints/pose_human.pt --steps 7000
	$(PY) -m zpt_lib.cli train pose --profile full --data data/full --shape checkpoints/shape_paper_mlp_human.pt \
		--field paper-mlp --out checkpoints/pose_paper_mlp_human.pt
	$(PY) -m zpt_lib.cli train pose --profile full --data data/full --shape checkpoints/shape_human_no_inverse.pt \
		--out checkpoints/no_inverse/pose_human.pt --steps 2000

clean:
	rm -rf out data .pytest_cache
