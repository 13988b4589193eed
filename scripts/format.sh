#!/usr/bin/env bash
# Formats the C++ sources (src, include, test, examples) with clang-format 14 and the
# repository's .clang-format, or with --check only lists the files that are not formatted
# (exit 1 if any; test_sources runs it).
# Usage: scripts/format.sh [--check]
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."
FORMAT=${CLANG_FORMAT:-clang-format-14}
command -v "$FORMAT" >/dev/null || { echo "format: $FORMAT not found (scripts/install_deps.sh installs it)" >&2; exit 2; }
mapfile -t FILES < <(git ls-files 'src/*.cpp' 'src/*.hpp' 'include/*.hpp' 'include/*.h' 'test/*.cpp' 'test/*.hpp' \
                     'examples/*.cpp' 'examples/*.hpp' 2>/dev/null || find src include test examples -name '*.[ch]pp')
if [[ "${1:-}" == --check ]]; then
  bad=0
  for f in "${FILES[@]}"; do
    if ! "$FORMAT" --style=file --dry-run -Werror "$f" >/dev/null 2>&1; then
      echo "format: not formatted: $f"
      bad=1
    fi
  done
  echo "format: ${#FILES[@]} files checked"
  exit "$bad"
fi
"$FORMAT" --style=file -i "${FILES[@]}"
echo "format: ${#FILES[@]} files formatted"
