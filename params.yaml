# Parameters of every stage. `env` picks the environment; `dvc exp run -S env=four_rooms` switches
# the whole pipeline. Budgets live in each env block, e.g. `-S envs.umaze.ppo.timesteps=5000`.
env: umaze
seeds:  # PPO seeds of every env: train_ppo trains the runs of new ones, keeps the others
- 0
- 1
- 2
- 3
- 4
statistics:  # bootstrap confidence intervals over seeds in aggregate (pcrl/analysis/statistics.py)
  resamples: 10000
  confidence: 0.95
  seed: 0
  success_levels:  # steps to first reach these success rates, per scheme
  - 0.8
  - 0.9
ppo_presets:
  # Named PPO settings an env block takes with `ppo.preset` (they replace the block's own), e.g.
  # `dvc exp run -S envs.umaze.ppo.preset=ppo2`.
  ppo2:  # stable-baselines (v2) PPO2's defaults, the library the paper trains with
    n_steps: 128
    batch_size: 256  # nminibatches 4: n_steps * n_envs / 4 at n_envs 8
    n_epochs: 4  # noptepochs
    learning_rate: 0.00025
    gae_lambda: 0.95  # lam
    gamma: 0.99
    ent_coef: 0.01
    clip_range: 0.2
    clip_range_vf: 0.2  # cliprange_vf None: the value is clipped at cliprange
    value_loss: ppo2  # half the larger of the clipped and unclipped squared errors
    max_grad_norm: 0.5
    learning_rate_decay: false

envs:
  umaze:
    kind: gridworld
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 100
      spawn: all  # or far: episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #...............#
        #...............#
        #...............#
        #...#.......#...#
        #...#.......#...#
        #...#.......#...#
        #...#...G...#...#
        #...#.......#...#
        #...#.......#...#
        #...#########...#
        #...............#
        #...............#
        #...............#
        #...............#
        #...............#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  four_rooms:
    kind: gridworld
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 100
      spawn: all  # or far: episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #.......#.......#
        #.G.....#.......#
        #.......#.......#
        #...............#
        #.......#.......#
        #.......#.......#
        #.......#.......#
        ############.####
        #.......#.......#
        #.......#.......#
        #.......#.......#
        #...............#
        #.......#.......#
        #.......#.......#
        #.......#.......#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  block_maze:
    kind: gridworld
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 100
      spawn: all  # or far: episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #.............G.#
        #...............#
        #..####...####..#
        #..####...####..#
        #..####...####..#
        #..####...####..#
        #...............#
        #...............#
        #...............#
        #..####...####..#
        #..####...####..#
        #..####...####..#
        #..####...####..#
        #...............#
        #...............#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  serpentine:  # a long winding corridor: shortest paths up to ~8x a 100-step walk's reach
    kind: gridworld
    seed: 0
    online:  # the online schemes' rounds (pcrl/representation/online.py)
      every: 16  # PPO rollouts between two rounds (bench/online_overhead.py: every 4 is 2.3x an offline run's wall)
      steps: 100  # CPC batches per round
      episodes: 200  # the agent's latest finished episodes a round trains on
      held_out: 0.1  # every 10th finished episode: the quality gate's windows
      head_every: 2  # passing rounds between two fits of the env's head (cpc.geodesic), from scratch
      head_steps: 1000  # the head fit's steps online (cpc.geodesic.fit_steps offline)
      min_accuracy_ratio: 3.0  # the gate: held-out top-1 accuracy this many times chance
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 300  # the far end is ~127 moves from the goal
      spawn: all  # or far: episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #...............#
        ###############.#
        #...............#
        #.###############
        #...............#
        ###############.#
        #...............#
        #.###############
        #...............#
        ###############.#
        #...............#
        #.###############
        #...............#
        ###############.#
        #G..............#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      - embedding
      - potential
      - oracle
      - embedding_online
      - potential_online
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: centred  # minus its mean over the free cells (the raw map, `observation`, is the paper's: docs/results.md)
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  umaze_far:  # U-Maze, every episode starting in the far third of the path distance to the goal
    kind: gridworld
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 100
      spawn: far  # episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #...............#
        #...............#
        #...............#
        #...#.......#...#
        #...#.......#...#
        #...#.......#...#
        #...#...G...#...#
        #...#.......#...#
        #...#.......#...#
        #...#########...#
        #...............#
        #...............#
        #...............#
        #...............#
        #...............#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      - embedding
      - potential
      - oracle
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: centred  # minus its mean over the free cells (the raw map, `observation`, is the paper's: docs/results.md)
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  four_rooms_far:  # Four-Rooms, every episode starting in the far third of the path distance to the goal
    kind: gridworld
    seed: 0
    online:  # the online schemes' rounds (pcrl/representation/online.py)
      every: 4  # PPO rollouts between two rounds
      steps: 100  # CPC batches per round
      episodes: 200  # the agent's latest finished episodes a round trains on
      held_out: 0.1  # every 10th finished episode: the quality gate's windows
      head_every: 4  # passing rounds between two fits of the env's head (cpc.geodesic), from scratch
      head_steps: 1000  # the head fit's steps online (cpc.geodesic.fit_steps offline)
      min_accuracy_ratio: 3.0  # the gate: held-out top-1 accuracy this many times chance
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 100
      spawn: far  # episodes start only in the far third of the path distance to the goal
      maze: |
        #################
        #.......#.......#
        #.G.....#.......#
        #.......#.......#
        #...............#
        #.......#.......#
        #.......#.......#
        #.......#.......#
        ############.####
        #.......#.......#
        #.......#.......#
        #.......#.......#
        #...............#
        #.......#.......#
        #.......#.......#
        #.......#.......#
        #################
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 100
    cpc:
      window_stride: 1
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: graph
        states: 20000
        neighbours: 0
        dimensions: 8
        fit_steps: 3000
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
      standardize: false
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
    cluster:
      states: 3000
      k: 4
      tsne_perplexity: 30.0
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:  # or ppo2: stable-baselines' PPO2 defaults, the paper's PPO (ppo_presets)
      log_std_init: 0.0
      normalize_reward: false
      learning_rate_decay: false
      schemes:
      - sparse
      - cluster
      - embedding
      - potential
      - oracle
      timesteps: 153600
      eval_every: 10240
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      cluster_bonus: 1.0  # the cluster_bonus scheme's reward for first entering the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: centred  # minus its mean over the free cells (the raw map, `observation`, is the paper's: docs/results.md)
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
  pendulum:
    kind: pendulum
    seed: 0
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 200
      goal_angle: 0.1
      hold_steps: 5
      hand_alpha: 0.1
      hand_beta: 0.001
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 300
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      standardize: false
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 10
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
      window_stride: 5
      geodesic:  # the CPC embedding itself (the paper); docs/latent-geometry.md
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:
      cluster_first_fraction: 0.5
      cluster_bonus: 1.0
      schemes:
      - sparse
      - hand
      - raw
      - embedding
      - potential
      - oracle
      timesteps: 204800
      eval_every: 10240
      eval_episodes: 50
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: true  # docs/design.md, the control envs
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
      normalize_reward: true
      log_std_init: 0.0
    online:  # the online schemes' rounds (pcrl/representation/online.py)
      every: 2  # PPO rollouts between two rounds
      steps: 100  # CPC batches per round
      episodes: 100  # the agent's latest finished episodes a round trains on
      held_out: 0.1  # every 10th finished episode: the quality gate's windows
      head_every: 4  # passing rounds between two fits of the env's head (cpc.geodesic), from scratch
      head_steps: 1000  # the head fit's steps online (cpc.geodesic.fit_steps offline)
      min_accuracy_ratio: 3.0  # the gate: held-out top-1 accuracy this many times chance
    textures:  # §6.2 (stages collect_frames, train_frames, texture): frames over 3 families, wood held out
      size: 64
      train:
      - bricks
      - sand
      - cloth
      held_out: wood
      collect:
        trajectories: 200
        steps: 150
        hold_steps: 1
      cpc:  # Table A.2: two 3x3 convolutions of stride 2, GRU context; the autoencoder's budget too
        encoder: conv
        hidden_dim: 16
        embedding_dim: 32
        standardize: true
        normalize_embedding: true
        context_dim: 256
        context_length: 10
        predict_length: 10
        epochs: 10
        batch_size: 32
        negatives: batch  # the paper's in-batch InfoNCE; textures.negatives sets each CPC's
        learning_rate: 0.001
        window_stride: 10
        geodesic:
        held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
        min_accuracy_ratio: 3.0
      negatives:  # one CPC each: negatives from the batch (the paper's), or from the window's walk
      - batch
      - walk
      probe:
        states: 1000
        instances: 8
        k: 4
        ridge: 1.0
        seed: 1
  reacher:
    kind: reacher
    seed: 0
    online:  # the online schemes' rounds (pcrl/representation/online.py)
      every: 2  # PPO rollouts between two rounds
      steps: 100  # CPC batches per round
      episodes: 100  # the agent's latest finished episodes a round trains on
      held_out: 0.1  # every 10th finished episode: the quality gate's windows
      head_every: 4  # passing rounds between two fits of the env's head (cpc.geodesic), from scratch
      head_steps: 1000  # the head fit's steps online (cpc.geodesic.fit_steps offline)
      min_accuracy_ratio: 3.0  # the gate: held-out top-1 accuracy this many times chance
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 50
      goal_radius: 0.02
      hand_alpha: 0.1
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 500
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      standardize: true
      normalize_embedding: true
      context_dim: 256
      context_length: 20
      predict_length: 20
      epochs: 10
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
      window_stride: 10
      geodesic:  # the CPC embedding itself (the paper); docs/latent-geometry.md
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:
      cluster_first_fraction: 0.5
      cluster_bonus: 1.0
      schemes:
      - sparse
      - hand
      - raw
      - embedding
      - potential
      - oracle
      timesteps: 1003520  # the paper: near-perfect embedding performance by 750k
      eval_every: 20480
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
      normalize_reward: true
      log_std_init: 0.0
  reacher_features:  # §6.1: the embedding as the policy's input (features) against as its reward
    kind: reacher
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 50
      goal_radius: 0.02
      hand_alpha: 0.1
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 200
      steps: 500
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      standardize: true
      normalize_embedding: true
      context_dim: 256
      context_length: 20
      predict_length: 20
      epochs: 10
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
      window_stride: 10
      geodesic:  # the CPC embedding itself (the paper); docs/latent-geometry.md
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:
      cluster_first_fraction: 0.5
      cluster_bonus: 1.0
      schemes:
      - sparse
      - features
      - embedding
      timesteps: 1003520  # reacher's: its sparse and embedding runs, to the bit
      eval_every: 20480
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
      normalize_reward: true
      log_std_init: 0.0
  halfcheetah:
    kind: halfcheetah
    seed: 0
    online:  # no online scheme listed (pcrl/representation/online.py)
    textures:  # only pendulum has the texture study (§6.2)
    walker:  # only antmaze drives its agent with a pre-trained walker
    task:
      max_steps: 1000
      goal_x: 10.0
      hand_alpha: 0.01
    collect:
      hold_steps: 1
      lockstep: 1  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
      trajectories: 500
      steps: 1000
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      standardize: false
      normalize_embedding: true
      context_dim: 256
      context_length: 50
      predict_length: 50
      epochs: 5
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
      window_stride: 20
      geodesic:  # the CPC embedding itself (the paper); docs/latent-geometry.md
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      bands: 10
      pairs: 2000
    ppo:
      preset:
      cluster_first_fraction: 0.5
      cluster_bonus: 1.0
      schemes:
      - sparse
      - hand
      - raw
      - raw_potential
      - embedding
      - potential
      - oracle
      timesteps: 409600
      eval_every: 20480
      eval_episodes: 10
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 5
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
      normalize_reward: true
      log_std_init: 0.0
  antmaze:
    kind: antmaze
    seed: 0
    online:  # the online schemes' rounds (pcrl/representation/online.py)
      every: 1  # PPO rollouts between two rounds
      steps: 100  # CPC batches per round
      episodes: 100  # the agent's latest finished episodes a round trains on
      held_out: 0.1  # every 10th finished episode: the quality gate's windows
      head_every: 4  # passing rounds between two fits of the env's head (cpc.geodesic), from scratch
      head_steps: 1000  # the head fit's steps online (cpc.geodesic.fit_steps offline)
      min_accuracy_ratio: 3.0  # the gate: held-out top-1 accuracy this many times chance
    textures:  # only pendulum has the texture study (§6.2)
    task:
      # HIRO's U at its 8 m scale; G the goal cell (its centre is (0, 0), the goal the 2 m square
      # around it), S the start cell. A thin wall replaces the U's inner wall: it leaves a passage at
      # the right only, so the start is 8 m from the goal in a straight line and ~27 m along the maze.
      maze: |
        #####
        #S..#
        #G..#
        #####
      thin_walls:  # segments [[x0, y0], [x1, y1]]
      - - - -4.0
          - 4.0
        - - 12.0
          - 4.0
      cell_size: 8.0
      thin_wall_thickness: 0.2
      goal_size: 2.0
      ant_radius: 0.5
      resolution: 0.25
      keep_clear: 1.5
      clear_cost: 4.0
      start_noise: 1.5
      low_level_steps: 10
      max_steps: 600
      contact_forces: true
      wall_height: 1.5
      recover_fallen: true
    walker:
      seed: 0
      timesteps: 802816  # 196 rollouts of 8 × 512
      n_envs: 8
      learning_rate: 0.0003
      n_steps: 512
      batch_size: 256
      n_epochs: 10
      gamma: 0.99
      gae_lambda: 0.95
      clip_range: 0.2
      ent_coef: 0.0
      max_grad_norm: 0.5
      log_std_init: -0.5
      net_arch:
      - 256
      - 256
      norm_obs: true
      norm_reward: true
      clip_obs: 10.0
      command_every: 50
      episode_steps: 1000
      ctrl_cost: 0.5
      healthy_reward: 1.0
      healthy_z:
      - 0.2
      - 1.0
      min_up: 0.0
      quality_steps: 1000
      quality_switch_every: 10
      integrator: rk4  # ant.xml's; implicitfast costs a third of the physics but its walker does not walk (docs/design.md, AntMaze)
    collect:
      trajectories: 500
      steps: 1000
      hold_steps: 10
      lockstep: 25  # trajectories walked together: one group of the data set (pcrl/data/exploration.py)
      workers: 2  # processes collecting at once; the bytes do not depend on it
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      standardize: true
      normalize_embedding: true
      context_dim: 256
      context_length: 30
      predict_length: 30
      epochs: 5
      batch_size: 32
      negatives: batch  # the paper's in-batch InfoNCE
      learning_rate: 0.001
      window_stride: 20
      geodesic:  # null: the CPC embedding itself (the paper); docs/latent-geometry.md
        method: temporal  # no state recurs: steps between states learnt by TD, not a graph
        dimensions: 16
        fit_steps: 60000
        batch_size: 512
        learning_rate: 0.0003
        discount: 0.99
        expectile: 0.9
        future_goals: 0.625
        target_rate: 0.005
      held_out: 0.1  # share of the walks CPC never trains on: the quality gate's windows
      min_accuracy_ratio: 3.0
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      pairs: 2000
      bands: 10
    ppo:
      preset:
      cluster_first_fraction: 0.5
      cluster_bonus: 1.0
      schemes:
      - sparse
      - hand
      - raw
      - embedding
      - potential
      - oracle
      timesteps: 49152  # hand and embedding pilots reach 100 % by 20k, sparse 0 % to 61k (docs/design.md, AntMaze)
      eval_every: 8192  # 7 evaluations; each simulates up to 10 × 600 steps (docs/design.md, AntMaze)
      eval_episodes: 10
      eval_deterministic: true
      n_envs: 8
      workers: 2  # runs at once on this machine (local processes, or the CPUs of a Ray started here)
      backend: local  # or ray: every (scheme, seed) run a Ray task on $RAY_ADDRESS, else on a Ray started here
      ray_cpus: 1  # CPUs a Ray task reserves
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      clip_range_vf:  # no value clipping (SB3); the ppo2 preset clips at 0.2
      input: observation  # the env's observation (the paper); centred (mazes): minus its mean over the free cells
      potential_scale: 10.0  # potential and oracle schemes: Φ at the goal, falling linearly to 0 at the farthest state
      value_loss: sb3  # SB3's value loss; ppo2: stable-baselines' PPO2's (pcrl/rl/ppo2.py)
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch:
      - 64
      - 64
      normalize_reward: true
      log_std_init: 0.0
