# Helpers for the shell tests (sourced): counters and checks that each count one pass or fail.
# The script ends with: echo "NAME: $pass passed, $fail failed"; [[ $fail -eq 0 ]]
PY=/usr/bin/python3
pass=0
fail=0
ok() { pass=$((pass + 1)); }
bad() { fail=$((fail + 1)); echo "FAIL: $*" >&2; }

# check DESCRIPTION COMMAND...: the command must succeed.
check() {
  local what=$1
  shift
  if "$@"; then ok; else bad "$what"; fi
}

# pycheck DESCRIPTION PYTHON [ARGS...]: a Python snippet that exits 0 on success.
pycheck() {
  local what=$1
  shift
  if $PY -c "$@"; then ok; else bad "$what"; fi
}

# expect_error CODE FRAGMENT OUTPUT -- command...: exit CODE, one line naming FRAGMENT, no OUTPUT.
expect_error() {
  local want=$1 frag=$2 out=$3
  shift 4
  local err got
  err=$("$@" 2>&1 >/dev/null)
  got=$?
  if [[ $got -ne $want ]]; then bad "exit $got (want $want): $*: $err"; return; fi
  if [[ $(printf '%s' "$err" | grep -c .) -ne 1 ]]; then bad "error is not one line: $*: $err"; return; fi
  if ! grep -qi -- "$frag" <<<"$err"; then bad "error lacks '$frag': $*: $err"; return; fi
  if [[ -n $out && -e $out ]]; then bad "left $out behind: $*"; return; fi
  ok
}

# json_check FILE PYTHON_EXPRESSION (j is the parsed object).
json_check() {
  if $PY -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if ($2) else 1)" "$1"; then ok; else bad "json check '$2' on $(cat "$1")"; fi
}

# json_cmd OUT EXPR COMMAND...: the command must succeed, and its stdout (saved as OUT) pass EXPR.
json_cmd() {
  local out=$1 expr=$2
  shift 2
  if "$@" >"$out"; then json_check "$out" "$expr"; else bad "exit $?: $*"; fi
}
