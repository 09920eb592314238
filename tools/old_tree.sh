# Sourced by tools/*_vs.sh after `set -euo pipefail` and COMMIT=...: the older commit checked out
# in a temporary worktree and laid out as an import tree at $WORK/base (the package-dir mapping
# of pyproject.toml, by hand), removed on exit. Sets ROOT, PY (this checkout's venv) and WORK.
ROOT=$(pwd)
PY=$ROOT/.venv/bin/python
WORK=$(mktemp -d)
trap 'git -C "$ROOT" worktree remove --force "$WORK/old" >/dev/null 2>&1 || true; rm -rf "$WORK"' EXIT
git -C "$ROOT" worktree add --detach "$WORK/old" "$COMMIT" >/dev/null 2>&1
mkdir -p "$WORK/base"
cp -r "$WORK/old/beetle_sim" "$WORK/base/"
for d in envs controllers experiments assets; do cp -r "$WORK/old/$d" "$WORK/base/beetle_sim/$d"; done
