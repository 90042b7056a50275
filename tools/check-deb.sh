#!/usr/bin/env bash
# Build the Debian package in its own build tree and check it with lintian.
# Usage: tools/check-deb.sh [SOURCE_DIR] [BUILD_DIR]
# Exit 0: package built, zero lintian errors; 1: failure; 77: lintian not
# installed (skipped: `apt-get install lintian` to run it).
set -euo pipefail
src=${1:-$(cd "$(dirname "$0")/.." && pwd)}
build=${2:-$src/build-deb}

if ! command -v lintian >/dev/null 2>&1; then
  echo "check-deb: SKIPPED: lintian is not installed (apt-get install lintian)"
  exit 77
fi

launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# Only what the package holds is built (the binaries and their man pages), and
# cpack's install step does not rebuild everything (CMAKE_SKIP_INSTALL_ALL_DEPENDENCY).
cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
  -DAGRILOC_BUILD_TESTS=OFF -DAGRILOC_BUILD_BENCHMARKS=OFF -DCMAKE_SKIP_INSTALL_ALL_DEPENDENCY=ON \
  "${launcher[@]}" >/dev/null
cmake --build "$build" -j"${AGRILOC_JOBS:-2}" --target agrilocd agriloc agriloc_man >/dev/null
rm -f "$build"/agriloc_*.deb
(cd "$build" && cpack -G DEB >/dev/null)
deb=$(ls "$build"/agriloc_*.deb)
echo "check-deb: built $deb"

# What the issue list asks for, checked directly (lintian would also say).
contents=$(dpkg-deb -c "$deb")
for f in ./usr/share/doc/agriloc/copyright ./usr/share/doc/agriloc/changelog.gz \
         ./usr/share/man/man1/agriloc.1.gz ./usr/share/man/man8/agrilocd.8.gz ./usr/bin/agrilocd ./usr/bin/agriloc; do
  grep -q " $f\$" <<<"$contents" || { echo "check-deb: FAIL: $f missing from the package"; exit 1; }
done
conffiles=$(dpkg-deb -I "$deb" conffiles)
for f in /etc/agriloc/agriloc.yaml /etc/agriloc/cyclonedds.xml /etc/agriloc/cyclonedds-lo.xml \
         /etc/agriloc/cyclonedds-robot.xml; do
  grep -qx "$f" <<<"$conffiles" || { echo "check-deb: FAIL: $f is not a conffile"; exit 1; }
done
etc_files=$(grep -o ' \./etc/agriloc/[^ ]*$' <<<"$contents" | sed 's/^ \.//' | grep -v '/$' || true)
for f in $etc_files; do
  grep -qx "$f" <<<"$conffiles" || { echo "check-deb: FAIL: $f is in /etc but not a conffile"; exit 1; }
done

report=$(lintian --tag-display-limit 0 "$deb" 2>&1 || true)
echo "$report"
errors=$(grep -c '^E: ' <<<"$report" || true)
warnings=$(grep -c '^W: ' <<<"$report" || true)
echo "check-deb: lintian: $errors errors, $warnings warnings"
[ "$errors" -eq 0 ]
