# On every pull request: a smoke reproduction of the default env with tiny budgets, then the
# markdown of `dvc metrics diff` against the base branch, posted (and updated) as a PR comment.
name: metrics diff
on:
  pull_request:
permissions:
  contents: read
  pull-requests: write
jobs:
  metrics-diff:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
        with:
          fetch-depth: 0
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install
        run: |
          python -m venv .venv
          .venv/bin/pip install --quiet torch==2.13.0
          .venv/bin/pip install --quiet -r requirements.lock
          .venv/bin/pip install --quiet --no-deps -e .
          touch .venv/.installed
      - name: Smoke reproduction (tiny budgets)
        run: |
          git config user.name "metrics-diff"
          git config user.email "metrics-diff@users.noreply.github.com"
          . .venv/bin/activate
          dvc exp run \
            -S envs.umaze.collect.trajectories=50 -S envs.umaze.cpc.epochs=1 \
            -S envs.umaze.ppo.timesteps=20480 -S envs.umaze.ppo.eval_every=10240 -S envs.umaze.ppo.eval_episodes=50
      - name: Metrics diff against the base branch
        run: |
          . .venv/bin/activate
          git fetch origin "${{ github.base_ref }}"
          {
            echo "## dvc metrics diff (smoke budgets) vs \`${{ github.base_ref }}\`"
            echo
            dvc metrics diff "origin/${{ github.base_ref }}" --md
            echo
            echo "_Smoke budgets: 50 trajectories, 1 CPC epoch, 20k PPO steps; full numbers come from \`make repro\`._"
          } > metrics-diff.md
          cat metrics-diff.md >> "$GITHUB_STEP_SUMMARY"
      - name: Post the comment
        uses: marocchino/sticky-pull-request-comment@v2
        with:
          header: metrics-diff
          path: metrics-diff.md
