"""Draw the learning curves: success rate on the sparse task per scheme, mean over seeds with its
bootstrap confidence band
(paper Figure 'Success Rate in GridWorld Environments'), beside it each tracked field at episode
end (HalfCheetah's x), and PPO's training diagnostics (approx KL,
clip fraction, entropy loss, explained variance, value and policy-gradient loss, learning rate; mean
over seeds) per learner, one panel each.

    python -m stages.plot --params params.yaml --curves metrics/umaze/curves \\
        --figure metrics/umaze/figures/learning_curves.png --diagnostics metrics/umaze/diagnostics \\
        --diagnostics-figure metrics/umaze/figures/ppo_diagnostics.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from pcrl import cli
from pcrl.analysis.summary import read_curve
from pcrl.envs import tracked_fields
from pcrl.errors import DataError
from pcrl.params import Params, load_params
from pcrl.reporting.plotting import plot_diagnostics, plot_learning_curves
from pcrl.rl import rewards
from pcrl.rl.diagnostics import PANELS, as_columns, learner_files, read_diagnostics


def plot(args: argparse.Namespace, params: Params) -> None:
    rewards.check_schemes(params.env, params.active)
    panels: dict[str, dict] = {"success rate": {}}
    learners = {}
    for scheme in params.active.ppo.schemes:  # every input read before any figure is written
        c = read_curve(Path(args.curves) / f"{scheme}.tsv")
        panels["success rate"][scheme] = (c["timesteps"], c["success_rate"], c["success_low"], c["success_high"])
        for name in tracked_fields(params.active):  # e.g. HalfCheetah's x where the episodes end
            column = f"end_{name}"
            if column not in c:
                raise DataError(f"{args.curves}/{scheme}.tsv: no {column} column (re-run aggregate)")
            panels.setdefault(f"{name} at episode end", {})[scheme] = (
                c["timesteps"], c[column], c[f"{column}_low"], c[f"{column}_high"]
            )
        files = learner_files(Path(args.diagnostics), scheme)
        if not files:
            raise DataError(f"{args.diagnostics}/{scheme}.tsv: file not found (run the aggregate stage)")
        learners |= {f.stem: (scheme, as_columns(read_diagnostics(f))) for f in files}
    n = len(params.seeds)
    seeds = f"{n} seed{'s' * (n > 1)}"
    colours = rewards.colours()
    title = f"{params.env}: success on the sparse task ({seeds}, mean and {params.statistics.confidence:.0%} CI)"
    plot_learning_curves(panels, title, args.figure, colours)
    title = f"{params.env}: PPO training diagnostics (mean over {seeds})"
    plot_diagnostics(learners, PANELS, title, args.diagnostics_figure, colours)


def main() -> None:
    p = cli.parser(__doc__)
    p.add_argument("--curves", required=True, help="folder of mean curves from the aggregate stage")
    p.add_argument("--figure", required=True, help="output: learning curves (PNG)")
    p.add_argument("--diagnostics", required=True, help="folder of mean PPO diagnostics from the aggregate stage")
    p.add_argument("--diagnostics-figure", required=True, help="output: PPO diagnostics, one panel each (PNG)")
    cli.run(plot, p.parse_args(), load_params)


if __name__ == "__main__":
    main()
