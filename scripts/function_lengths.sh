#!/usr/bin/env bash
# Lists the library and app functions longer than a limit (default 80 lines), longest first,
# as measured by Universal Ctags (the lines from a function's first to its last line).
# Usage: scripts/function_lengths.sh [limit]
set -euo pipefail
cd "$(dirname "$0")/.."
limit="${1:-80}"
ctags -R --languages=C++ --kinds-C++=f --fields=+ne -f - core calib fitting solver_bridge synth app |
  awk -F'\t' -v limit="$limit" '{
    line = ""; end = "";
    for (i = 4; i <= NF; i++) {
      if ($i ~ /^line:/) line = substr($i, 6);
      if ($i ~ /^end:/) end = substr($i, 5);
    }
    if (end != "" && end - line + 1 > limit) printf "%5d  %s:%s  %s\n", end - line + 1, $2, line, $1
  }' | sort -rn
