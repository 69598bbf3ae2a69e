# Sourced by the shell tests that check our output with outside readers from npm.
#   magpie_npm_install NAME NODE_DIR PACKAGE@VERSION ...
# Installs the packages by name into NODE_DIR (once: each is looked for in node_modules) and sets
# NODE_MODULES to NODE_DIR/node_modules. Exits 77 (ctest: skipped), saying why under NAME, when
# node or npm are missing or the registry cannot be reached (npm's output in NODE_DIR/npm.log).
magpie_npm_install() {
  local name="$1" dir="$2"
  shift 2
  if ! command -v node > /dev/null || ! command -v npm > /dev/null; then
    echo "$name: node and npm needed (Debian nodejs, npm); skipped"
    exit 77
  fi
  mkdir -p "$dir"
  local p missing=0
  for p in "$@"; do
    [[ -d "$dir/node_modules/${p%@*}" ]] || missing=1
  done
  if [[ $missing == 1 ]]; then
    if ! (cd "$dir" && npm install --no-audit --no-fund --silent "$@" > npm.log 2>&1); then
      echo "$name: npm install failed (registry unreachable?), see $dir/npm.log; skipped"
      exit 77
    fi
  fi
  NODE_MODULES="$dir/node_modules"
}
