# The rule for every workflow here: each `run:` line is, verbatim, a command that
# scripts/check.sh runs (or scripts/check.sh itself), so that what passes locally passes here.
# scripts/lint.sh checks this rule and lints these files with actionlint.
#
# Figures: every shipped scenario rendered headless (lavapipe, no GPU), uploaded as an
# artifact. To render your own scenarios in your repository, see docs/cli.md.
name: figures
on:
  push:
    branches: [main]
  workflow_dispatch:
permissions:
  contents: read
jobs:
  figures:
    runs-on: ubuntu-latest
    container: rust:1.95-bookworm
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v5
      - run: bash scripts/setup.sh
      - run: mkdir -p artifacts
      - run: cargo build --bin contraction-lab
      - run: target/debug/contraction-lab figures --scenarios assets/scenarios --out artifacts/figures
      - uses: actions/upload-artifact@v6
        with:
          name: figures
          path: artifacts/figures
