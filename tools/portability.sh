#!/usr/bin/env bash
# The portability check of issue 18: `make test` on three clean clones of HEAD, each with its own
# fresh caches (Taichi kernels, settled equilibria):
#   plain      as CI runs it;
#   nosimd     numpy's dispatched SIMD paths switched off (NPY_DISABLE_CPU_FEATURES: the
#              AVX-512 group where the CPU has it, else AVX2/FMA3), so its transcendental
#              functions take other code paths, as on another CPU;
#   perturbed  the packaged rest geometry moved by up to 1e-12 mm (tools/perturb_geometry.py).
# Usage: tools/portability.sh [plain|nosimd|perturbed ...]   (default: all three, one after
# another; about 8 minutes each on 2 cores). Logs: $WORK/<name>.log (WORK defaults to a new
# temporary folder); the last line of each is printed.
set -uo pipefail
src=$(git -C "$(dirname "$0")" rev-parse --show-toplevel)
WORK=${WORK:-$(mktemp -d)}
names=("$@")
[[ ${#names[@]} -gt 0 ]] || names=(plain nosimd perturbed)

features=$(python3 - <<'PY'
import re
flags = open("/proc/cpuinfo").read()
print("AVX512F AVX512CD AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR X86_V4"
      if re.search(r"\bavx512f\b", flags) else "AVX2 FMA3 X86_V3")
PY
)

status=0
for name in "${names[@]}"; do
    dir="$WORK/$name"
    rm -rf "$dir" && git clone -q "$src" "$dir" || exit 1
    env=(XDG_CACHE_HOME="$dir/.cache" CI=true)
    case $name in
        plain) ;;
        nosimd) env+=(NPY_DISABLE_CPU_FEATURES="$features") ;;
        perturbed) python3 "$dir/tools/perturb_geometry.py" "$dir/tongue_ti/data/geometry.json" \
                       --mm 1e-12 >/dev/null || exit 1 ;;
        *) echo "unknown run '$name' (plain, nosimd, perturbed)" >&2; exit 2 ;;
    esac
    start=$SECONDS
    (cd "$dir" && env "${env[@]}" make test) >"$WORK/$name.log" 2>&1
    rc=$?
    [[ $rc -eq 0 ]] || status=1
    echo "$name (rc $rc, $((SECONDS - start)) s${env[2]:+, ${env[2]}}): $(tail -n 1 "$WORK/$name.log")"
done
echo "logs in $WORK"
exit $status
