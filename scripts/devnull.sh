# Sourced by the scripts that run cargo. On some machines (this project's CI machine among them)
# /dev/null is a regular file, not the null device: what one process writes to it stays there,
# and the next process that reads it gets that text. Every cargo command starts by running
# `rustc -` with /dev/null as its standard input to learn the target; when a build script of the
# previous cargo command had left a rustc error message in the file, that probe compiled the
# message and cargo stopped with "failed to run `rustc` to learn about target-specific
# information". Emptying the file before each cargo command makes it read as empty again; on a
# real null device this does nothing. Cargo also keeps its probes' answers in
# target/.rustc_info.json; that cache is removed with the text (cargo rebuilds it in a few
# milliseconds), so no answer read while the file held text can outlive it.
empty_dev_null() {
  if [ -f /dev/null ] && [ ! -c /dev/null ]; then
    { : >/dev/null; } 2>/dev/null || true
    rm -f "${CARGO_TARGET_DIR:-target}/.rustc_info.json"
  fi
}
