#!/usr/bin/env bash
# report/html: a small run of every demo stage (SERDP_DEMO_SMALL=1 scripts/demo), its report.html
# loaded in headless Chromium. Checks: the page's scripts ran without error and wrote their
# status, both 3D views drew pixels (WebGL), the pictures are inline, nothing comes from the network. The
# screenshot stays in OUT/report.png for a person to look at.
#   report_html_test.sh BIN_DIR OUT_DIR
set -uo pipefail
bin="$1" out="$2"
src="$(cd "$(dirname "$0")/../.." && pwd)"
fail() { echo "report/html: FAIL: $*" >&2; exit 1; }
rm -rf "$out" && mkdir -p "$out" || fail "cannot create $out"
start=$(date +%s)
SERDP_DEMO_SMALL=1 BIN="$bin" "$src/scripts/demo" "$out/demo" >"$out/demo.log" 2>&1 ||
  fail "scripts/demo exited $? (see $out/demo.log)"
echo "report/html: small demo took $(($(date +%s) - start)) s"
html="$out/demo/report.html"
[ -s "$html" ] || fail "no $html"
for f in three.min.js viewer3d.js; do [ -s "$out/demo/$f" ] || fail "$f not beside the report"; done
grep -q 'src="http' "$html" && fail "the page loads something from the network"

"$src/scripts/report/screenshot" "$html" "$out/report.png" 1280x2600 >"$out/dom.html" || fail "chromium failed ($?)"
[ -s "$out/report.png" ] || fail "no screenshot"
status="$(grep -o '<span id="status"[^>]*>[^<]*' "$out/dom.html")"
echo "report/html: $status"
case "$status" in
  *'data-state="ready"'*) ;;
  *) fail "the page's scripts did not finish: $status" ;;
esac
# Each 3D view drew something ("N px drawn" with N > 0) in WebGL.
for view in slam fusion; do
  px="$(sed -n "s/.*$view: [0-9]* points, \([0-9]*\) px drawn.*/\1/p" <<<"$status")"
  [ -n "$px" ] && [ "$px" -gt 1000 ] || fail "3D view '$view' drew ${px:-no} pixels"
done
grep -q '(WebGL)' <<<"$status" || fail "no WebGL (2D fallback): $status"
# Inline pictures: stereo pair, fan, trajectory plots, the comparison.
imgs=$(grep -o '<img src="data:image/png;base64,' "$out/dom.html" | wc -l)
[ "$imgs" -ge 8 ] || fail "only $imgs inline pictures"
for caption in 'left camera' 'right camera' 'sonar fan' 'plots/xy.png' 'fused: top view' 'vision alone: top view'; do
  grep -q "$caption" "$out/dom.html" || fail "no picture '$caption'"
done
grep -q 'class="verdict' "$out/dom.html" || fail "no verdict"
echo "report/html: ok, $imgs pictures, screenshot $out/report.png"
