#!/usr/bin/env bash
# Browser tests of the result pages: installs what is missing (Debian's chromium, the npm
# packages of package-lock.json; never a browser download), builds `uam`, writes the result
# folders of the paper scenarios, of the smoke campaign and of a 3-case quad-arm3 robustness
# campaign, and the page of a made-up flight of
# the test robot tests/robots/hexarm (`uam animate --robot ... --html`) into target/, opens the pages in
# headless Chromium and keeps screenshots under target/browser-screenshots/.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
cd "$root"

if [ ! -x /usr/bin/chromium ]; then
  echo "installing Debian's chromium"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update
  apt-get install -y chromium
fi
/usr/bin/chromium --version || true
command -v node >/dev/null || { echo "error: node (Node.js 20) is needed" >&2; exit 2; }
node --version

(cd "$here" && npm ci --no-audit --no-fund)

cargo build --release --locked -p uam-cli
out="$root/target/browser-out"
rm -rf "$out"
"$root/target/release/uam" run --out "$out" >/dev/null
"$root/target/release/uam" campaign campaigns/smoke.toml --out "$out" --quiet >/dev/null
# A campaign on a robot file's robot: the shipped quad-arm3 robustness campaign on 3 cases.
sed -e 's/^runs = 100$/runs = 3/' \
  -e "s|^base = \"quad-arm3-base.toml\"|base = \"$root/campaigns/quad-arm3-base.toml\"|" \
  campaigns/quad-arm3-robustness.toml >"$out/quad-arm3-robustness.toml"
"$root/target/release/uam" campaign "$out/quad-arm3-robustness.toml" --out "$out" --quiet >/dev/null
mkdir -p "$out/hexarm" "$root/target/browser-screenshots"
node "$here/robot-flight.mjs" "$out/hexarm"
"$root/target/release/uam" animate --robot tests/robots/hexarm.toml \
  --states "$out/hexarm/hexarm-states.csv" --inputs "$out/hexarm/hexarm-inputs.csv" \
  --html "$out/hexarm/index.html" >/dev/null

cd "$here"
UAM_RESULTS="$out" UAM_SCREENSHOTS="$root/target/browser-screenshots" node --test
