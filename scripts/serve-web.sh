#!/usr/bin/env bash
# Serves dist/ on http://127.0.0.1:${PORT:-8765}/ (build it first with scripts/build-web.sh).
set -euo pipefail
cd "$(dirname "$0")/../dist"
exec python3 -m http.server "${PORT:-8765}" --bind 127.0.0.1
