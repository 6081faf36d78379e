#!/usr/bin/env bash
# Build an earlier commit of protodisk as a benchmark baseline.
#
# Usage: benchmarks/build_baseline.sh COMMIT DIR [PYTHON]
#
#   COMMIT  any commit of this repository (e.g. 5fe4c86)
#   DIR     where the baseline goes, outside the repository (e.g. /work/baseline-5fe4c86);
#           created, refused if it already holds a baseline
#   PYTHON  interpreter to base the environment on (default: the .venv/bin/python of
#           this checkout, else of the main checkout when this is a git worktree, else
#           python3)
#
# Makes, in DIR:
#   src/     `git archive COMMIT`: the commit's tree, no git worktree (nothing is
#            registered in the repository)
#   target/  the commit's own CARGO_TARGET_DIR, so neither your target/ nor main's is touched
#   venv/    a Python environment where `import protodisk` is COMMIT's package with its
#            own compiled engine: `pip install src` through maturin (the
#            non-editable form of the Makefile's `install`, without the test extras,
#            which a benchmark does not need), release profile of the commit's Cargo.toml
#   COMMIT   the full commit hash, written last (its presence means the build finished)
#
# The dependencies (numpy, pandas, pydantic, ...) are pinned to the versions PYTHON's
# environment has (`pip freeze` as constraints), so the two builds differ in
# protodisk alone. Needs the package registries (PyPI, crates.io) or their caches.
# A full release build takes several minutes on 2 cores.
#
# Then: python benchmarks/step.py --baseline-venv DIR/venv ...
set -euo pipefail

if [[ $# -lt 2 || $# -gt 3 ]]; then
    sed -n '4,11p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
repo=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
commit=$(git -C "$repo" rev-parse --verify "$1^{commit}")
dir=$2
python=${3:-}
if [[ -z $python ]]; then
    main=$(dirname "$(git -C "$repo" rev-parse --path-format=absolute --git-common-dir)")
    python=python3
    for candidate in "$repo/.venv/bin/python" "$main/.venv/bin/python"; do
        if [[ -x $candidate ]]; then
            python=$candidate
            break
        fi
    done
fi
if [[ -e $dir/COMMIT ]]; then
    echo "$dir already holds the baseline of $(cat "$dir/COMMIT")" >&2
    exit 1
fi
dir=$(realpath -m "$dir")
case $dir/ in
"$repo"/*)
    echo "DIR must lie outside the repository ($repo)" >&2
    exit 1
    ;;
esac
echo "baseline $commit into $dir, environment based on $python"
mkdir -p "$dir"

rm -rf "$dir/src" "$dir/venv"
mkdir "$dir/src"
git -C "$repo" archive "$commit" | tar -x -C "$dir/src"

"$python" -m pip freeze --exclude-editable | grep -v -i '^protodisk' >"$dir/constraints.txt"
"$python" -m venv "$dir/venv"
"$dir/venv/bin/python" -m pip install --quiet --upgrade pip
CARGO_TARGET_DIR=$dir/target "$dir/venv/bin/python" -m pip install \
    --constraint "$dir/constraints.txt" "$dir/src"

# From outside src/, so the archive's python/ cannot shadow the installed package.
(cd "$dir" && venv/bin/python -c \
    "import protodisk, protodisk._engine as e; print('baseline', protodisk.__file__, e.__file__)")
echo "$commit" >"$dir/COMMIT"
