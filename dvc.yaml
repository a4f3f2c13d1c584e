# The pipeline, templated on ${env} (params.yaml): `dvc repro` runs the default env,
# `dvc exp run -S env=four_rooms` another one. Each stage is a short CLI in stages/.
stages:
  # Every stage descends from this one: an env that is no block of `envs` (`-S env=nope`) is one
  # line naming the known envs, before DVC looks for that env's keys.
  check_params:
    cmd: >-
      python -m stages.check_params --out models/${env}/params.ok
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/walker.py
      - stages/__init__.py
      - stages/check_params.py
    params:
      - env
    outs:
      - models/${env}/params.ok

  # AntMaze's frozen walker. Every other env has `walker: null`: the stage then only writes that
  # (DVC stages cannot be conditional), so `dvc repro` on them trains nothing.
  train_walker:
    cmd: >-
      python -m stages.train_walker --out models/${env}/walker --metrics metrics/${env}/walker.json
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
      - models/${env}/params.ok
    params:
      - envs.${env}.kind
      - envs.${env}.walker
    outs:
      - models/${env}/walker
      - metrics/${env}/walker.json:
          cache: false

  collect:
    cmd: >-
      python -m stages.collect --walker models/${env}/walker --out data/${env} --metrics metrics/${env}/collect.json
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/exploration.py
      - pcrl/data/trajectories.py
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/walker.py
      - stages/__init__.py
      - stages/collect.py
      - models/${env}/walker
    params:
      - env
      - envs.${env}.kind
      - envs.${env}.seed
      - envs.${env}.task
      - envs.${env}.collect
    outs:
      - data/${env}/trajectories.parquet
      - data/${env}/trajectories.mcap
      - metrics/${env}/collect.json:
          cache: false

  train_cpc:
    cmd: >-
      python -m stages.train_cpc --data data/${env}/trajectories.parquet --model models/${env}/cpc.pt
      --metrics metrics/${env}/cpc.json --curve metrics/${env}/cpc_curve.tsv
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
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
      - data/${env}/trajectories.parquet
    params:
      - env
      - envs.${env}.seed
      - envs.${env}.cpc
    outs:
      - models/${env}/cpc.pt
      - metrics/${env}/cpc.json:
          cache: false
      - metrics/${env}/cpc_curve.tsv:
          cache: false

  cluster:
    cmd: >-
      python -m stages.cluster --data data/${env}/trajectories.parquet --cpc models/${env}/cpc.pt
      --clusters models/${env}/clusters.json --metrics metrics/${env}/cluster.json
      --figure metrics/${env}/figures/clusters.png
    deps:
      - pcrl/__init__.py
      - pcrl/analysis/__init__.py
      - pcrl/analysis/geometry.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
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
      - data/${env}/trajectories.parquet
      - models/${env}/cpc.pt
    params:
      - env
      - envs.${env}.kind
      - envs.${env}.seed
      - envs.${env}.task
      - envs.${env}.cluster
    outs:
      - models/${env}/clusters.json
      - metrics/${env}/cluster.json:
          cache: false
      - metrics/${env}/figures/clusters.png:
          cache: false

  distance:
    cmd: >-
      python -m stages.distance --data data/${env}/trajectories.parquet --cpc models/${env}/cpc.pt --metrics metrics/${env}/distance.json
      --figure metrics/${env}/figures/distance.png --heatmap metrics/${env}/figures/latent_to_goal.png
    deps:
      - pcrl/__init__.py
      - pcrl/analysis/__init__.py
      - pcrl/analysis/geometry.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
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
      - data/${env}/trajectories.parquet
      - models/${env}/cpc.pt
    params:
      - env
      - envs.${env}.kind
      - envs.${env}.seed
      - envs.${env}.task
      - envs.${env}.distance
    outs:
      - metrics/${env}/distance.json:
          cache: false
      - metrics/${env}/figures/distance.png:
          cache: false
      - metrics/${env}/figures/latent_to_goal.png:
          cache: false

  # §6.2, texture-agnostic CPC: Pendulum frames over textures, CPC against an autoencoder. Only an
  # env with a `textures` block (pendulum) does work here; every other env writes none.json.
  collect_frames:
    cmd: python -m stages.collect_frames --out data/${env}/frames
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/exploration.py
      - pcrl/data/trajectories.py
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/walker.py
      - stages/__init__.py
      - stages/collect_frames.py
      - models/${env}/params.ok
    params:
      - env
      - envs.${env}.kind
      - envs.${env}.seed
      - envs.${env}.task
      - envs.${env}.textures
    outs:
      - data/${env}/frames

  train_frames:
    cmd: python -m stages.train_frames --data data/${env}/frames --out models/${env}/frames
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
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
      - data/${env}/frames
    params:
      - env
      - envs.${env}.seed
      - envs.${env}.textures
    outs:
      - models/${env}/frames

  texture:
    cmd: python -m stages.texture --models models/${env}/frames --out metrics/${env}/texture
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
      - pcrl/envs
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
      - models/${env}/frames
    params:
      - env
      - envs.${env}.textures
    outs:
      - metrics/${env}/texture:
          cache: false

  # One stage for every (scheme, seed) run, so that ppo.backend=ray can keep all of them in flight.
  # Both outputs persist: a run whose receipt (models/<env>/ppo/seed<N>/runs.json) still stands is
  # kept, so `dvc exp run -S 'seeds=[0,1,2,3,4,5]'` trains only seed 5's runs (pcrl/rl/receipts.py).
  train_ppo:
    cmd: >-
      python -m stages.train_ppo --clusters models/${env}/clusters.json --cpc models/${env}/cpc.pt
      --walker models/${env}/walker --walks data/${env}/trajectories.parquet --models models/${env}/ppo
      --metrics metrics/${env}/ppo
    deps:
      - pcrl/__init__.py
      - pcrl/atomic.py
      - pcrl/cli.py
      - pcrl/codebase.py
      - pcrl/config.py
      - pcrl/data/__init__.py
      - pcrl/data/trajectories.py
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/representation/__init__.py
      - pcrl/representation/cpc.py
      - pcrl/representation/frozen.py
      - pcrl/representation/geodesic.py
      - pcrl/rl
      - pcrl/walker.py
      - stages/__init__.py
      - stages/train_ppo.py
      - data/${env}/trajectories.parquet
      - models/${env}/clusters.json
      - models/${env}/cpc.pt
      - models/${env}/walker
    params:
      - env
      - seeds
      - envs.${env}.kind
      - envs.${env}.task
      - envs.${env}.ppo
      - ppo_presets
    outs:
      - models/${env}/ppo:
          persist: true
      - metrics/${env}/ppo:
          cache: false
          persist: true

  aggregate:
    cmd: >-
      python -m stages.aggregate --runs metrics/${env}/ppo --cpc-metrics metrics/${env}/cpc.json
      --distance-metrics metrics/${env}/distance.json --walker-metrics metrics/${env}/walker.json --headline metrics/${env}/headline.json
      --summary metrics/${env}/summary.json --table metrics/${env}/summary.md --curves metrics/${env}/curves
      --diagnostics metrics/${env}/diagnostics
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
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/representation/__init__.py
      - pcrl/representation/cpc.py
      - pcrl/representation/frozen.py
      - pcrl/representation/geodesic.py
      - pcrl/rl/__init__.py
      - pcrl/rl/diagnostics.py
      - pcrl/rl/evaluation.py
      - pcrl/rl/rewards
      - pcrl/walker.py
      - stages/__init__.py
      - stages/aggregate.py
      - metrics/${env}/ppo
      - metrics/${env}/cpc.json
      - metrics/${env}/distance.json
      - metrics/${env}/walker.json
    params:
      - env
      - seeds
      - statistics
      - ppo_presets
      - envs.${env}
    outs:
      - metrics/${env}/headline.json:
          cache: false
      - metrics/${env}/summary.json:
          cache: false
      - metrics/${env}/summary.md:
          cache: false
      - metrics/${env}/curves:
          cache: false
      - metrics/${env}/diagnostics:
          cache: false

  plot:
    cmd: >-
      python -m stages.plot --curves metrics/${env}/curves --figure metrics/${env}/figures/learning_curves.png
      --diagnostics metrics/${env}/diagnostics --diagnostics-figure metrics/${env}/figures/ppo_diagnostics.png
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
      - pcrl/envs
      - pcrl/errors.py
      - pcrl/kernels.py
      - pcrl/params.py
      - pcrl/params_trace.py
      - pcrl/reporting/__init__.py
      - pcrl/reporting/plotting.py
      - pcrl/representation/__init__.py
      - pcrl/representation/cpc.py
      - pcrl/representation/frozen.py
      - pcrl/representation/geodesic.py
      - pcrl/rl/__init__.py
      - pcrl/rl/diagnostics.py
      - pcrl/rl/evaluation.py
      - pcrl/rl/rewards
      - pcrl/walker.py
      - stages/__init__.py
      - stages/plot.py
      - metrics/${env}/curves
      - metrics/${env}/diagnostics
    params:
      - env
      - seeds
      - statistics.confidence
      - envs.${env}.kind
      - envs.${env}.ppo.schemes
      - envs.${env}.ppo.input  # check_schemes: centred only on a maze kind
      - ppo_presets
    outs:
      - metrics/${env}/figures/learning_curves.png:
          cache: false
      - metrics/${env}/figures/ppo_diagnostics.png:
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
