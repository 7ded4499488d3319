#!/bin/sh
# Fails, naming the files, when any tracked C++ file differs from what
# clang-format makes of it (.clang-format: Google style, 100 columns).
# Fix with: git ls-files '*.cpp' '*.h' | xargs clang-format -i
set -eu
cd "$(dirname "$0")/.."
command -v clang-format >/dev/null || { echo "check-format: clang-format is missing (scripts/install-deps.sh installs it)" >&2; exit 1; }
# One clang-format run for the whole tree; per file only to name the culprits.
if git ls-files '*.cpp' '*.h' | xargs clang-format --dry-run --Werror >/dev/null 2>&1; then
  echo "check-format: $(git ls-files '*.cpp' '*.h' | wc -l) files clang-formatted"
  exit 0
fi
bad=""
for f in $(git ls-files '*.cpp' '*.h'); do
  clang-format --dry-run --Werror "$f" >/dev/null 2>&1 || bad="$bad $f"
done
if [ -n "$bad" ]; then
  echo "check-format: not clang-formatted:$bad" >&2
  echo "check-format: fix with: clang-format -i$bad" >&2
else
  echo "check-format: clang-format failed on the tree as a whole but on no file alone:" >&2
  git ls-files '*.cpp' '*.h' | xargs clang-format --dry-run --Werror >/dev/null
fi
exit 1
