# Posts (and updates) the comment that metrics-diff.yml built for a pull request. It runs in the
# base repository's context, so it can comment on pull requests from forks, and for that reason it
# never checks out or runs the pull request's code: it only downloads the artifact, checks that the
# pull-request number is a number and that the text fits a comment, and posts it.
name: metrics comment
on:
  workflow_run:  # zizmor: ignore[dangerous-triggers] no checkout, no code from the PR is run
    workflows: ["metrics diff"]
    types: [completed]
permissions: {}
jobs:
  comment:
    if: github.event.workflow_run.event == 'pull_request' && github.event.workflow_run.conclusion == 'success'
    runs-on: ubuntu-latest
    timeout-minutes: 10
    permissions:
      actions: read  # download the artifact of the other run
      pull-requests: write
    steps:
      - uses: actions/download-artifact@3e5f45b2cfb9172054b4087a40e8e0b5a5461e7c  # v8.0.1
        with:
          name: metrics-diff
          path: comment
          run-id: ${{ github.event.workflow_run.id }}
          github-token: ${{ github.token }}
      - name: Check the artifact
        id: pr
        run: |
          number="$(head -c 20 comment/pr-number | tr -d '[:space:]')"
          if ! [[ "${number}" =~ ^[0-9]+$ ]]; then echo "pr-number is not a number" >&2; exit 1; fi
          echo "number=${number}" >> "$GITHUB_OUTPUT"
          head -c 65000 comment/metrics-diff.md > comment/body.md
      - uses: marocchino/sticky-pull-request-comment@5770ad5eb8f42dd2c4f34da00c94c5381e49af88  # v3.0.5
        with:
          header: metrics-diff
          number: ${{ steps.pr.outputs.number }}
          path: comment/body.md
