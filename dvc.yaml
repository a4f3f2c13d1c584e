# The pipeline, templated on ${env} (params.yaml): `dvc repro` runs the default env,
# `dvc exp run -S env=four_rooms` another one. Each stage is a short CLI in stages/, and a
# `foreach` over that one env (its body says ${item}), so that dvc.lock keeps an entry per stage
# and env (`collect@umaze`, `collect@antmaze`, ...): a clone's `dvc repro` of any committed env
# then finds its own.
stages:
  # Every stage descends from this one, and DVC runs it on every repro (a few seconds): it refuses
  # whatever the whole params file gets wrong before any work (an env that is no block of `envs`,
  # `-S env=nope`, is one line naming the known envs, before DVC looks for that env's keys), and
  # writes the files of the env's kind and schemes (pcrl/registry_code.py) that the stages below
  # depend on instead of every module of the two registries: a new kind or scheme module, or an
  # edit to another env's kind, reruns nothing of this env.
  check_params:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.check_params --out models/${item}/params.ok --code models/${item}/code
      always_changed: true
      params:
        - env
      outs:
        - models/${item}/params.ok
        - models/${item}/code/kind.json
        - models/${item}/code/schemes.json

  # AntMaze's frozen walker. Every other env has `walker: null`: the stage then only writes that
  # (DVC stages cannot be conditional), so `dvc repro` on them trains nothing.
  train_walker:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.train_walker --out models/${item}/walker --metrics metrics/${item}/walker.json
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params_trace.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/train_walker.py
        - models/${item}/params.ok
      params:
        - envs.${item}.kind
        - envs.${item}.walker
      outs:
        - models/${item}/walker
        - metrics/${item}/walker.json:
            cache: false

  collect:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.collect --walker models/${item}/walker --out data/${item} --metrics metrics/${item}/collect.json
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/exploration.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/walker.py
        - pcrl/workers.py
        - stages/__init__.py
        - stages/collect.py
        - models/${item}/code/kind.json
        - models/${item}/walker
      params:
        - env
        - envs.${item}.kind
        - envs.${item}.seed
        - envs.${item}.task
        - envs.${item}.collect
      outs:
        - data/${item}/trajectories.parquet
        - data/${item}/trajectories.mcap
        - metrics/${item}/collect.json:
            cache: false

  train_cpc:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.train_cpc --data data/${item}/trajectories.parquet --model models/${item}/cpc.pt
        --metrics metrics/${item}/cpc.json --curve metrics/${item}/cpc_curve.tsv
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/representation/__init__.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/train_cpc.py
        - models/${item}/code/kind.json
        - data/${item}/trajectories.parquet
      params:
        - env
        - envs.${item}.seed
        - envs.${item}.cpc
      outs:
        - models/${item}/cpc.pt
        - metrics/${item}/cpc.json:
            cache: false
        - metrics/${item}/cpc_curve.tsv:
            cache: false

  cluster:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.cluster --data data/${item}/trajectories.parquet --cpc models/${item}/cpc.pt
        --clusters models/${item}/clusters.json --metrics metrics/${item}/cluster.json
        --figure metrics/${item}/figures/clusters.png
      deps:
        - pcrl/__init__.py
        - pcrl/analysis/__init__.py
        - pcrl/analysis/geometry.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/gridworld.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/task.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/reporting/__init__.py
        - pcrl/reporting/plotting.py
        - pcrl/representation/__init__.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/cluster.py
        - models/${item}/code/kind.json
        - data/${item}/trajectories.parquet
        - models/${item}/cpc.pt
      params:
        - env
        - envs.${item}.kind
        - envs.${item}.seed
        - envs.${item}.task
        - envs.${item}.cluster
      outs:
        - models/${item}/clusters.json
        - metrics/${item}/cluster.json:
            cache: false
        - metrics/${item}/figures/clusters.png:
            cache: false

  distance:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.distance --data data/${item}/trajectories.parquet --cpc models/${item}/cpc.pt --metrics metrics/${item}/distance.json
        --figure metrics/${item}/figures/distance.png --heatmap metrics/${item}/figures/latent_to_goal.png
      deps:
        - pcrl/__init__.py
        - pcrl/analysis/__init__.py
        - pcrl/analysis/geometry.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/gridworld.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/task.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/reporting/__init__.py
        - pcrl/reporting/plotting.py
        - pcrl/representation/__init__.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/distance.py
        - models/${item}/code/kind.json
        - data/${item}/trajectories.parquet
        - models/${item}/cpc.pt
      params:
        - env
        - envs.${item}.kind
        - envs.${item}.seed
        - envs.${item}.task
        - envs.${item}.distance
      outs:
        - metrics/${item}/distance.json:
            cache: false
        - metrics/${item}/figures/distance.png:
            cache: false
        - metrics/${item}/figures/latent_to_goal.png:
            cache: false

  # §6.2, texture-agnostic CPC: Pendulum frames over textures, CPC against an autoencoder. Only an
  # env with a `textures` block (pendulum) does work here; every other env writes none.json.
  collect_frames:
    foreach: ["${env}"]
    do:
      cmd: python -m stages.collect_frames --out data/${item}/frames
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/exploration.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/pendulum.py
        - pcrl/envs/task.py
        - pcrl/envs/textures.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/walker.py
        - pcrl/workers.py
        - stages/__init__.py
        - stages/collect_frames.py
        - models/${item}/code/kind.json
      params:
        - env
        - envs.${item}.kind
        - envs.${item}.seed
        - envs.${item}.task
        - envs.${item}.textures
      outs:
        - data/${item}/frames

  train_frames:
    foreach: ["${env}"]
    do:
      cmd: python -m stages.train_frames --data data/${item}/frames --out models/${item}/frames
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/representation/__init__.py
        - pcrl/representation/autoencoder.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/train_frames.py
        - models/${item}/code/kind.json
        - data/${item}/frames
      params:
        - env
        - envs.${item}.seed
        - envs.${item}.textures
      outs:
        - models/${item}/frames

  texture:
    foreach: ["${env}"]
    do:
      cmd: python -m stages.texture --models models/${item}/frames --out metrics/${item}/texture
      deps:
        - pcrl/__init__.py
        - pcrl/analysis/__init__.py
        - pcrl/analysis/geometry.py
        - pcrl/analysis/texture_probe.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/pendulum.py
        - pcrl/envs/task.py
        - pcrl/envs/textures.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/reporting/__init__.py
        - pcrl/reporting/plotting.py
        - pcrl/representation/__init__.py
        - pcrl/representation/autoencoder.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/texture.py
        - models/${item}/code/kind.json
        - models/${item}/frames
      params:
        - env
        - envs.${item}.textures
      outs:
        - metrics/${item}/texture:
            cache: false

  # One stage for every (scheme, seed) run, so that ppo.backend=ray can keep all of them in flight.
  # Both outputs persist: a run whose receipt (models/<env>/ppo/seed<N>/runs.json) still stands is
  # kept, so `dvc exp run -S 'seeds=[0,1,2,3,4,5]'` trains only seed 5's runs (pcrl/rl/receipts.py).
  train_ppo:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.train_ppo --clusters models/${item}/clusters.json --cpc models/${item}/cpc.pt
        --walker models/${item}/walker --walks data/${item}/trajectories.parquet --models models/${item}/ppo
        --metrics metrics/${item}/ppo
      deps:
        - pcrl/__init__.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/codebase.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/antmaze.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/maze_geometry.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/representation/__init__.py
        - pcrl/representation/cpc.py
        - pcrl/representation/geodesic.py
        - pcrl/rl/__init__.py
        - pcrl/rl/backends.py
        - pcrl/rl/diagnostics.py
        - pcrl/rl/evaluation.py
        - pcrl/rl/ppo.py
        - pcrl/rl/ppo2.py
        - pcrl/rl/receipts.py
        - pcrl/rl/rewards/__init__.py
        - pcrl/rl/sweep.py
        - pcrl/walker.py
        - pcrl/workers.py
        - stages/__init__.py
        - stages/train_ppo.py
        - models/${item}/code/kind.json
        - models/${item}/code/schemes.json
        - data/${item}/trajectories.parquet
        - models/${item}/clusters.json
        - models/${item}/cpc.pt
        - models/${item}/walker
      params:
        - env
        - seeds
        - envs.${item}.kind
        - envs.${item}.task
        - envs.${item}.online  # the online schemes; the cpc keys they read all change cpc.pt, a dep
        - envs.${item}.ppo
        - ppo_presets
      outs:
        - models/${item}/ppo:
            persist: true
        - metrics/${item}/ppo:
            cache: false
            persist: true

  aggregate:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.aggregate --runs metrics/${item}/ppo --cpc-metrics metrics/${item}/cpc.json
        --distance-metrics metrics/${item}/distance.json --walker-metrics metrics/${item}/walker.json --headline metrics/${item}/headline.json
        --summary metrics/${item}/summary.json --table metrics/${item}/summary.md --curves metrics/${item}/curves
        --diagnostics metrics/${item}/diagnostics
      deps:
        - pcrl/__init__.py
        - pcrl/analysis/__init__.py
        - pcrl/analysis/statistics.py
        - pcrl/analysis/summary.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/rl/__init__.py
        - pcrl/rl/diagnostics.py
        - pcrl/rl/evaluation.py
        - pcrl/rl/rewards/__init__.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/aggregate.py
        - models/${item}/code/kind.json
        - models/${item}/code/schemes.json
        - metrics/${item}/ppo
        - metrics/${item}/cpc.json
        - metrics/${item}/distance.json
        - metrics/${item}/walker.json
      params:
        - env
        - seeds
        - statistics
        - ppo_presets
        - envs.${item}
      outs:
        - metrics/${item}/headline.json:
            cache: false
        - metrics/${item}/summary.json:
            cache: false
        - metrics/${item}/summary.md:
            cache: false
        - metrics/${item}/curves:
            cache: false
        - metrics/${item}/diagnostics:
            cache: false

  plot:
    foreach: ["${env}"]
    do:
      cmd: >-
        python -m stages.plot --curves metrics/${item}/curves --figure metrics/${item}/figures/learning_curves.png
        --diagnostics metrics/${item}/diagnostics --diagnostics-figure metrics/${item}/figures/ppo_diagnostics.png
      deps:
        - pcrl/__init__.py
        - pcrl/analysis/__init__.py
        - pcrl/analysis/geometry.py
        - pcrl/analysis/statistics.py
        - pcrl/analysis/summary.py
        - pcrl/atomic.py
        - pcrl/cli.py
        - pcrl/config.py
        - pcrl/data/__init__.py
        - pcrl/data/trajectories.py
        - pcrl/envs/__init__.py
        - pcrl/envs/kind.py
        - pcrl/envs/maze.py
        - pcrl/envs/task.py
        - pcrl/errors.py
        - pcrl/kernels.py
        - pcrl/params.py
        - pcrl/params_trace.py
        - pcrl/reporting/__init__.py
        - pcrl/reporting/plotting.py
        - pcrl/rl/__init__.py
        - pcrl/rl/diagnostics.py
        - pcrl/rl/evaluation.py
        - pcrl/rl/rewards/__init__.py
        - pcrl/walker.py
        - stages/__init__.py
        - stages/plot.py
        - models/${item}/code/kind.json
        - models/${item}/code/schemes.json
        - metrics/${item}/curves
        - metrics/${item}/diagnostics
      params:
        - env
        - seeds
        - statistics.confidence
        - envs.${item}.kind
        - envs.${item}.ppo.schemes
        - envs.${item}.ppo.input  # check_schemes: centred only on a maze kind
        - envs.${item}.online  # check_schemes: an online scheme needs the block
        - ppo_presets
      outs:
        - metrics/${item}/figures/learning_curves.png:
            cache: false
        - metrics/${item}/figures/ppo_diagnostics.png:
            cache: false

# Every env's headline numbers stay on main as committed files, so `dvc metrics show` and
# `dvc exp show` list them all and `dvc metrics diff` fits a PR comment. The details (summary.json,
# cpc.json, distance.json, cluster.json, collect.json, per-seed runs) are committed beside them.
metrics:
  - metrics/umaze/headline.json
  - metrics/four_rooms/headline.json
  - metrics/block_maze/headline.json
  - metrics/serpentine/headline.json
  - metrics/pendulum/headline.json
  - metrics/reacher/headline.json
  - metrics/reacher_features/headline.json
  - metrics/halfcheetah/headline.json
  - metrics/antmaze/headline.json
  - metrics/pendulum/texture/headline.json

plots:
  - umaze success rate:
        x: timesteps
        y:
          metrics/umaze/curves/sparse.tsv: success_rate
          metrics/umaze/curves/cluster.tsv: success_rate
  - four_rooms success rate:
        x: timesteps
        y:
          metrics/four_rooms/curves/sparse.tsv: success_rate
          metrics/four_rooms/curves/cluster.tsv: success_rate
  - block_maze success rate:
        x: timesteps
        y:
          metrics/block_maze/curves/sparse.tsv: success_rate
          metrics/block_maze/curves/cluster.tsv: success_rate
  - serpentine success rate:
        x: timesteps
        y:
          metrics/serpentine/curves/sparse.tsv: success_rate
          metrics/serpentine/curves/cluster.tsv: success_rate
  - pendulum success rate:
        x: timesteps
        y:
          metrics/pendulum/curves/sparse.tsv: success_rate
          metrics/pendulum/curves/hand.tsv: success_rate
          metrics/pendulum/curves/raw.tsv: success_rate
          metrics/pendulum/curves/embedding.tsv: success_rate
  - reacher success rate:
        x: timesteps
        y:
          metrics/reacher/curves/sparse.tsv: success_rate
          metrics/reacher/curves/hand.tsv: success_rate
          metrics/reacher/curves/raw.tsv: success_rate
          metrics/reacher/curves/embedding.tsv: success_rate
  - reacher_features success rate:
        x: timesteps
        y:
          metrics/reacher_features/curves/sparse.tsv: success_rate
          metrics/reacher_features/curves/features.tsv: success_rate
          metrics/reacher_features/curves/embedding.tsv: success_rate
  - halfcheetah success rate:
        x: timesteps
        y:
          metrics/halfcheetah/curves/sparse.tsv: success_rate
          metrics/halfcheetah/curves/hand.tsv: success_rate
          metrics/halfcheetah/curves/raw.tsv: success_rate
          metrics/halfcheetah/curves/embedding.tsv: success_rate
  - antmaze success rate:
        x: timesteps
        y:
          metrics/antmaze/curves/sparse.tsv: success_rate
          metrics/antmaze/curves/hand.tsv: success_rate
          metrics/antmaze/curves/raw.tsv: success_rate
          metrics/antmaze/curves/embedding.tsv: success_rate
  - umaze PPO approx kl:
        x: timesteps
        y:
          metrics/umaze/diagnostics/sparse.tsv: approx_kl
          metrics/umaze/diagnostics/cluster_to_cluster.tsv: approx_kl
          metrics/umaze/diagnostics/cluster_to_goal.tsv: approx_kl
  - umaze PPO clip fraction:
        x: timesteps
        y:
          metrics/umaze/diagnostics/sparse.tsv: clip_fraction
          metrics/umaze/diagnostics/cluster_to_cluster.tsv: clip_fraction
          metrics/umaze/diagnostics/cluster_to_goal.tsv: clip_fraction
  - umaze PPO entropy loss:
        x: timesteps
        y:
          metrics/umaze/diagnostics/sparse.tsv: entropy_loss
          metrics/umaze/diagnostics/cluster_to_cluster.tsv: entropy_loss
          metrics/umaze/diagnostics/cluster_to_goal.tsv: entropy_loss
  - umaze PPO explained variance:
        x: timesteps
        y:
          metrics/umaze/diagnostics/sparse.tsv: explained_variance
          metrics/umaze/diagnostics/cluster_to_cluster.tsv: explained_variance
          metrics/umaze/diagnostics/cluster_to_goal.tsv: explained_variance
  - umaze PPO value loss:
        x: timesteps
        y:
          metrics/umaze/diagnostics/sparse.tsv: value_loss
          metrics/umaze/diagnostics/cluster_to_cluster.tsv: value_loss
          metrics/umaze/diagnostics/cluster_to_goal.tsv: value_loss
  - CPC training loss:
        x: step
        y:
          metrics/umaze/cpc_curve.tsv: loss
          metrics/four_rooms/cpc_curve.tsv: loss
          metrics/block_maze/cpc_curve.tsv: loss
          metrics/serpentine/cpc_curve.tsv: loss
          metrics/pendulum/cpc_curve.tsv: loss
          metrics/reacher/cpc_curve.tsv: loss
          metrics/reacher_features/cpc_curve.tsv: loss
          metrics/halfcheetah/cpc_curve.tsv: loss
          metrics/antmaze/cpc_curve.tsv: loss
  - metrics/umaze/figures
  - metrics/four_rooms/figures
  - metrics/block_maze/figures
  - metrics/serpentine/figures
  - metrics/pendulum/figures
  - metrics/reacher/figures
  - metrics/reacher_features/figures
  - metrics/halfcheetah/figures
  - metrics/antmaze/figures
  - metrics/pendulum/texture/frames.png
  - metrics/pendulum/texture/clusters.png
