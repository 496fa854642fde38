#!/bin/bash
# One free-engine step with the compliant heel pad (MODEL.md 6b variant 5) from the four
# near-standstill D F H orbits of docs/gait1-orbits (s4-*) and the gait1..3 presets, over
# pad stiffness k, damping c, friction mu and the arriving ankle (54 walkers per source):
# does a pad touchdown on a flat trailing foot (`D F`) go on to `H`? docs/gait-survey.md,
# "The heel pad, in the free engine", reads its output.
#
#   cargo build --release -p biped-cli && scripts/pad_sweep.sh > pad.txt
#
# One line per step: source, ankle, k, c, mu :: the raw label sequence | the failure kind
# (None if the step completed). BIPED names the binary (default target/release/biped).
set -euo pipefail
cd "$(dirname "$0")/.."
B=${BIPED:-target/release/biped}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for src in docs/gait1-orbits/s4-spring-ankle.toml docs/gait1-orbits/s4-torques-k.toml \
    docs/gait1-orbits/s4-foot-inertia.toml docs/gait1-orbits/s4-torques.toml \
    preset:gait2 preset:gait3 preset:gait1; do
    if [[ $src == preset:* ]]; then
        "$B" config --preset "${src#preset:}" > "$tmp/base.toml"
    else
        cp "$src" "$tmp/base.toml"
    fi
    for ankle in spring rigid; do
        for k in 1e5 1e6 1e7; do
            for c in 5.0 30.0 150.0; do
                for mu in 0.5 1.0 3.0; do
                    grep -v "^arrival_ankle\|^heel_pad\|^max_step_time" "$tmp/base.toml" |
                        sed "s/^\[sim\]/[sim]\narrival_ankle = \"$ankle\"\nmax_step_time = 8.0\nheel_pad = { stiffness = $k, damping = $c, friction = $mu }/" \
                            > "$tmp/p.toml"
                    out=$("$B" simulate --config "$tmp/p.toml" --steps 1 --json 2>/dev/null |
                        python3 -c "import json,sys; s=json.load(sys.stdin)['steps'][0]; f=s['failure']; print(s['sequence'], '|', f['kind'] if f else None)")
                    echo "$(basename "$src") $ankle k=$k c=$c mu=$mu :: $out"
                done
            done
        done
    done
done
