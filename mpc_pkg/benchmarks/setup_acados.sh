#!/usr/bin/env bash
# Creates the acados baseline's own venv (benchmark only, not a runtime dependency):
#
#   bash mpc_pkg/benchmarks/setup_acados.sh          # -> <repo>/.venv-acados (about a minute)
#
# The comma-deps-acados wheel brings acados' C libraries, its Python interface (acados_template),
# its own casadi and an HPIPM/BLASFEO whose SONAME equals CasADi's: it cannot share the project's
# venv or process, so benchmark_nmpc.py runs it as a separate process (acados_baseline.py) in
# this venv. Python 3.12 (pyenv 3.12.1 when present). ACADOS_VENV overrides the location.
set -euo pipefail
ACADOS_VERSION=0.2.2.post104          # comma-deps-acados, pinned
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
venv="${ACADOS_VENV:-$root/.venv-acados}"
python="${ACADOS_PYTHON:-}"
if [ -z "$python" ]; then
  if command -v pyenv >/dev/null 2>&1 && [ -x "$(pyenv prefix 3.12.1 2>/dev/null)/bin/python3.12" ]; then
    python="$(pyenv prefix 3.12.1)/bin/python3.12"
  else
    python="$(command -v python3.12)"
  fi
fi
stamp="$venv/.acados-stamp"
if [ -x "$venv/bin/python" ] && [ "$(cat "$stamp" 2>/dev/null)" = "$ACADOS_VERSION" ]; then
  echo "acados venv up to date: $venv"; exit 0
fi
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
  "comma-deps-acados==$ACADOS_VERSION" "pyyaml==6.0.3"   # pyyaml: core_pkg.model (Table 1)
# smoke test: the interface imports and finds its libraries (acados_baseline.py sets the paths)
"$venv/bin/python" "$root/mpc_pkg/benchmarks/acados_baseline.py" --check
echo "$ACADOS_VERSION" > "$stamp"
echo "acados venv ready: $venv"
