# The rule for every workflow here: each `run:` line is, verbatim, a command that
# scripts/check.sh runs (or scripts/check.sh itself), so that what passes locally passes here.
# scripts/lint.sh checks this rule and lints these files with actionlint.
#
# CI: the README's test command, the whole suite, on every push and pull request.
name: ci
on:
  push:
  pull_request:
permissions:
  contents: read
jobs:
  check:
    runs-on: ubuntu-latest
    # Debian as root, as scripts/setup.sh expects: it installs its packages with apt-get.
    container: rust:1.95-bookworm
    timeout-minutes: 90
    steps:
      - uses: actions/checkout@v5
      - run: bash scripts/check.sh
      - uses: actions/upload-artifact@v6
        if: always()
        with:
          name: artifacts
          path: artifacts
          if-no-files-found: ignore
