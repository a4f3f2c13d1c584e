"""The results tables of the README and docs/, one module per family of results: ``gridworld``
(§5.1's mazes and their studies), ``control`` (Pendulum, Reacher, HalfCheetah), ``antmaze``,
``encoders`` (§6 and CPC per env) and ``latent`` (the distance check over seeds); ``runs`` is the
table of every run they share. Each table is a function of the metrics folder."""
