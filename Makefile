# Two commands for a fresh machine (Python 3.11 + pip):
#   make repro   create .venv, install the pinned dependencies, run `dvc repro` (default env: umaze)
#   make test    the test suite (installs the same environment first)
PY := .venv/bin/python
VENV_STAMP := .venv/.installed

.PHONY: repro test report bench lint clean ray-extra paper provenance studies

$(VENV_STAMP): requirements.lock pyproject.toml
	python3.11 -m venv .venv 2>/dev/null || python3 -m venv .venv
	$(PY) -m pip install --quiet --upgrade pip
	# torch first, the exact CPU build, so nothing pulls a CUDA build
	$(PY) -m pip install --quiet torch==2.13.0
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps -e .
	touch $@

RAY_STAMP := .venv/.ray-installed

# The optional Ray backend (ppo.backend: ray): pip install '.[ray]', pinned.
ray-extra: $(RAY_STAMP)
$(RAY_STAMP): $(VENV_STAMP) requirements-ray.lock
	$(PY) -m pip install --quiet -r requirements-ray.lock
	touch $@

# params.yaml is checked before DVC reads it: DVC expands a YAML alias bomb until memory runs out.
repro: $(VENV_STAMP)
	. .venv/bin/activate && python -m pcrl.params && dvc repro && python -m pcrl.reporting.provenance --record

# two workers, one per core; each file with a module fixture on one worker (tests/conftest.py)
test: $(VENV_STAMP)
	. .venv/bin/activate && python -m pytest -q -n 2 --dist loadgroup --no-loadscope-reorder --durations=15

# The whole paper: every env whose committed results HEAD would not reproduce (provenance decides,
# and says which before it starts), one after another in this workspace, `dvc repro` with
# params.yaml's `env:` set to it (not `dvc exp run`, whose checkout of the baseline removes the
# outputs of the other envs, so that the run keys could keep none of their PPO runs), each
# recording its provenance and wall time; params.yaml back as it was; every current record's code
# named HEAD's (provenance --restamp); then every results table
# into metrics/report.md, README.md and docs/. Rerun after an interruption, or in a new clone after
# part of it was committed, it redoes only what is not current (within an env, PPO runs whose
# run keys still stand are kept). ENVS="a b" runs those envs, current or not.
# BACKEND=ray sends every env's PPO runs to Ray (RAY_ADDRESS).
ENVS ?=
BACKEND ?= local
paper: $(VENV_STAMP) $(if $(filter ray,$(BACKEND)),$(RAY_STAMP))
	@. .venv/bin/activate && { python -m pcrl.params || exit 1; }; envs="$(ENVS)"; [ -n "$$envs" ] || envs=$$(python -m pcrl.reporting.provenance --stale-envs) || exit 1; \
	  echo "make paper: envs to run: $${envs:-none}"; \
	  cp params.yaml .params.yaml.paper; \
	  for env in $$envs; do start=$$(date +%s); \
	  sed -e "s/^env: .*/env: $$env/" -e "/^  $$env:$$/,/^  [a-z_]*:$$/ s/^\(      backend:\).*/\1 $(BACKEND)/" \
	    .params.yaml.paper > params.yaml; \
	  dvc repro || { cp .params.yaml.paper params.yaml; exit 1; }; \
	  python -m pcrl.reporting.provenance --record $$env || { cp .params.yaml.paper params.yaml; exit 1; }; \
	  echo "make paper: $$env took $$(( $$(date +%s) - start )) s"; done; \
	  mv .params.yaml.paper params.yaml
	. .venv/bin/activate && python -m pcrl.reporting.provenance --restamp && python -m pcrl.reporting.report > metrics/report.md \
	  && python -m pcrl.reporting.report --write

# Every study part whose committed output HEAD would not make again (the study records decide; it
# says which before it starts and refuses at once when a pipeline output it reads is missing), one
# after another (python -m studies, its commands in studies/__main__.py); then the docs' tables.
studies: $(VENV_STAMP)
	. .venv/bin/activate && python -m studies && python -m pcrl.reporting.report --write

# The markdown a PR comment shows: headline metrics of the working tree against main, changed
# ones first, cut to fit a GitHub comment (pcrl/reporting/metrics_diff.py).
report: $(VENV_STAMP)
	. .venv/bin/activate && python -m pcrl.reporting.metrics_diff --base main

# Per env, stage and PPO run: where HEAD's code or params differ from what produced the committed
# results (pcrl/reporting/provenance.py).
provenance: $(VENV_STAMP)
	. .venv/bin/activate && python -m pcrl.reporting.provenance

bench: $(RAY_STAMP)
	. .venv/bin/activate && python -m bench.collect_speed && python -m bench.ppo_speed && python -m bench.embedding_reward_speed && python -m bench.antmaze_speed && python -m bench.antmaze_physics && python -m bench.ppo_backends && python -m bench.ppo_profile && python -m bench.kernel_pinning

lint: $(VENV_STAMP)
	. .venv/bin/activate && ruff check pcrl stages tests bench
