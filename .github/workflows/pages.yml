# The rule for every workflow here: each `run:` line is, verbatim, a command that
# scripts/check.sh runs (or scripts/check.sh itself), so that what passes locally passes here.
# scripts/lint.sh checks this rule and lints these files with actionlint.
#
# Pages: the browser demo (scripts/build-web.sh, output dist/) published to GitHub Pages.
name: pages
on:
  push:
    branches: [main]
  workflow_dispatch:
permissions:
  contents: read
concurrency:
  group: pages
  cancel-in-progress: false
jobs:
  build:
    runs-on: ubuntu-latest
    container: rust:1.95-bookworm
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v5
      - run: bash scripts/setup.sh
      - run: mkdir -p artifacts
      - run: bash scripts/build-web.sh | tee artifacts/wasm-size.txt
      - uses: actions/upload-pages-artifact@v4
        with:
          path: dist
  deploy:
    needs: build
    runs-on: ubuntu-latest
    permissions:
      pages: write
      id-token: write
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v5
