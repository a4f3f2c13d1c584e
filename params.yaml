# Parameters of every stage. `env` picks the environment; `dvc exp run -S env=four_rooms` switches
# the whole pipeline. Budgets live in each env block, e.g. `-S envs.umaze.ppo.timesteps=5000`.
env: umaze
seeds: [0, 1, 2]  # PPO seeds: train_ppo is a DVC matrix over them

envs:
  umaze:
    kind: gridworld
    seed: 0
    task:
      max_steps: 100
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
      trajectories: 200
      steps: 100
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      learning_rate: 0.001
    cluster:
      k: 4
      tsne_perplexity: 30.0
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, cluster]
      timesteps: 150000
      eval_every: 10000
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch: [64, 64]
  four_rooms:
    kind: gridworld
    seed: 0
    task:
      max_steps: 100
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
      trajectories: 200
      steps: 100
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      learning_rate: 0.001
    cluster:
      k: 4
      tsne_perplexity: 30.0
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, cluster]
      timesteps: 150000
      eval_every: 10000
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch: [64, 64]
  block_maze:
    kind: gridworld
    seed: 0
    task:
      max_steps: 100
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
      trajectories: 200
      steps: 100
    cpc:
      encoder: mlp
      hidden_dim: 64
      embedding_dim: 64
      normalize_embedding: true
      context_dim: 256
      context_length: 10
      predict_length: 10
      epochs: 2
      batch_size: 32
      learning_rate: 0.001
    cluster:
      k: 4
      tsne_perplexity: 30.0
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, cluster]
      timesteps: 150000
      eval_every: 10000
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2
      cluster_first_fraction: 0.5  # null: the share of spawn cells outside the goal's cluster
      gamma: 0.99
      ent_coef: 0.01
      learning_rate: 0.00025
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 128
      n_epochs: 10
      gae_lambda: 0.95
      net_arch: [64, 64]
  pendulum:
    kind: pendulum
    seed: 0
    task:
      max_steps: 200
      goal_angle: 0.1
      hold_steps: 5
      hand_alpha: 0.1
      hand_beta: 0.001
    collect:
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
      learning_rate: 0.001
      window_stride: 5
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, hand, raw, embedding]
      timesteps: 200000
      eval_every: 10000
      eval_episodes: 50
      eval_deterministic: true
      n_envs: 8
      workers: 2
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: true  # see README, "Design choices for the control envs"
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch: [64, 64]
      normalize_reward: true
      log_std_init: 0.0
  reacher:
    kind: reacher
    seed: 0
    task:
      max_steps: 50
      goal_radius: 0.02
      hand_alpha: 0.1
    collect:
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
      learning_rate: 0.001
      window_stride: 10
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, hand, raw, embedding]
      timesteps: 500000
      eval_every: 25000
      eval_episodes: 100
      eval_deterministic: true
      n_envs: 8
      workers: 2
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 10
      gae_lambda: 0.95
      net_arch: [64, 64]
      normalize_reward: true
      log_std_init: 0.0
  halfcheetah:
    kind: halfcheetah
    seed: 0
    task:
      max_steps: 1000
      goal_x: 10.0
      hand_alpha: 0.01
    collect:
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
      learning_rate: 0.001
      window_stride: 20
    cluster:
      k: 4
      tsne_perplexity: 30.0
      states: 3000
    distance:
      pairs: 2000
    ppo:
      schemes: [sparse, hand, raw, embedding]
      timesteps: 400000
      eval_every: 20000
      eval_episodes: 10
      eval_deterministic: true
      n_envs: 8
      workers: 2
      gamma: 0.99
      ent_coef: 0.0
      learning_rate: 0.001
      learning_rate_decay: false
      clip_range: 0.2
      max_grad_norm: 0.5
      batch_size: 128
      n_steps: 256
      n_epochs: 5
      gae_lambda: 0.95
      net_arch: [64, 64]
      normalize_reward: true
      log_std_init: 0.0
