# On every pull request, with read-only permissions: a smoke reproduction of the default env with
# tiny budgets, then the metrics comparison against the base branch (pcrl.reporting.metrics_diff, cut to fit
# a comment), uploaded as an artifact. This job runs the pull request's code, so it holds no write
# token; metrics-comment.yml, which never checks out or runs that code, posts the artifact.
name: metrics diff
on:
  pull_request:
permissions: {}
jobs:
  metrics-diff:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    permissions:
      contents: read
    steps:
      - uses: actions/checkout@3d3c42e5aac5ba805825da76410c181273ba90b1  # v7.0.1
        with:
          fetch-depth: 0  # the base branch too, for the comparison
          persist-credentials: false
      - uses: actions/setup-python@5fda3b95a4ea91299a34e894583c3862153e4b97  # v7.0.0
        with:
          python-version: "3.11"
      - name: Install
        run: |
          python -m venv .venv
          .venv/bin/pip install --quiet torch==2.13.0
          .venv/bin/pip install --quiet -r requirements.lock
          .venv/bin/pip install --quiet --no-deps -e .
      - name: Smoke reproduction (tiny budgets)
        run: |
          git config user.name "metrics-diff"
          git config user.email "metrics-diff@users.noreply.github.com"
          . .venv/bin/activate
          dvc exp run \
            -S envs.umaze.collect.trajectories=50 -S envs.umaze.cpc.epochs=1 \
            -S envs.umaze.ppo.timesteps=20480 -S envs.umaze.ppo.eval_every=10240 -S envs.umaze.ppo.eval_episodes=50
      - name: Metrics against the base branch
        env:
          BASE_REF: ${{ github.base_ref }}
          PR_NUMBER: ${{ github.event.pull_request.number }}
        run: |
          . .venv/bin/activate
          mkdir -p comment
          python -m pcrl.reporting.metrics_diff --base "origin/${BASE_REF}" --out comment/metrics-diff.md \
            --title "Metrics (smoke budgets) against \`${BASE_REF}\`" \
            --note "_Smoke budgets: 50 trajectories, 1 CPC epoch, 20k PPO steps; full numbers come from \`make repro\`._"
          echo "${PR_NUMBER}" > comment/pr-number
          cat comment/metrics-diff.md >> "$GITHUB_STEP_SUMMARY"
      - uses: actions/upload-artifact@bbbca2ddaa5d8feaa63e36b76fdaad77386f024f  # v7.0.0
        with:
          name: metrics-diff
          path: comment/
          retention-days: 7
