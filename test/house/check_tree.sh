#!/usr/bin/env bash
# Checks of the tree itself, as JUnit test cases (run by `make run_tests`, counted by scripts/test):
#   format  every C++ file in git follows .clang-format (clang-format --dry-run --Werror)
#   rosrun  `rosrun tabletop_segmentation tabletop_segment --help` works from the README's layout:
#           the install space that scripts/setup makes (fails when nothing is installed there)
# Usage: check_tree.sh SOURCE_DIR INSTALL_PREFIX RESULT.xml
set -uo pipefail
src=$1
prefix=$2
result=$3
mkdir -p "$(dirname "$result")"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

xml_escape() { sed -e 's/&/\&amp;/g' -e 's/</\&lt;/g' -e 's/>/\&gt;/g' -e 's/"/\&quot;/g'; }
cases=()
failures=0
record() {  # name status(pass|fail|skip) log
  local body=""
  case $2 in
    fail) body="<failure message=\"$1 failed\">$(head -c 20000 "$3" | xml_escape)</failure>"; failures=$((failures + 1)) ;;
    skip) body="<skipped message=\"$(head -c 300 "$3" | xml_escape)\"/>" ;;
  esac
  cases+=("<testcase classname=\"tree\" name=\"$1\">$body</testcase>")
  echo "[tree] $1: $2"
  [ "$2" = pass ] || head -n 40 "$3"
}

# ---- format ----
log=$tmp/format.log
if ! command -v clang-format >/dev/null; then
  echo "clang-format is not installed (scripts/setup installs it)" >"$log"
  record format fail "$log"
else
  (cd "$src" && git ls-files -z '*.cpp' '*.h' | xargs -0 clang-format --dry-run --Werror) >"$log" 2>&1
  if [ -s "$log" ]; then
    { echo "files not formatted with .clang-format (fix: clang-format -i FILE):"; grep -o "^[^:]*\.\(cpp\|h\)" "$log" | sort -u; } >"$tmp/f" && mv "$tmp/f" "$log"
    record format fail "$log"
  else
    record format pass "$log"
  fi
fi

# ---- rosrun from the README's layout ----
log=$tmp/rosrun.log
if [ ! -f "$prefix/setup.bash" ]; then
  echo "nothing installed in $prefix: run scripts/setup (or cmake --install) before the tests" >"$log"
  record rosrun fail "$log"
else
  env -i HOME="$HOME" PATH=/usr/bin:/bin bash -c "source '$prefix/setup.bash' && rosrun tabletop_segmentation tabletop_segment --help" >"$log" 2>&1 </dev/null
  if [ $? -eq 0 ] && grep -q -- "--input" "$log"; then record rosrun pass "$log"; else record rosrun fail "$log"; fi
fi

{
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo "<testsuite name=\"tree\" tests=\"${#cases[@]}\" failures=\"$failures\" errors=\"0\">"
  printf '%s\n' "${cases[@]}"
  echo '</testsuite>'
} >"$result"
exit 0
