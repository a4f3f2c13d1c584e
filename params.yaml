# Parameters of every stage. `env` picks the environment; `dvc exp run -S env=four_rooms` switches
# the whole pipeline. Budgets live in each env block, e.g. `-S envs.umaze.ppo.timesteps=5000`.
env: umaze
seeds: [0, 1, 2]  # PPO seeds: train_ppo is a DVC matrix over them

envs:
  umaze:
    kind: gridworld
    seed: 0
    gridworld:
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
    gridworld:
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
    gridworld:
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
