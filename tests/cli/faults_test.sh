#!/usr/bin/env bash
# Faults injected into `facsmap transfer`, `render` and `batch` as a machine inflicts them (issue 21). After every
# fault the earlier good output must be byte-identical, nothing partial may be left (staging directories, temporary
# files, lock files), and a rerun must succeed:
#  - SIGKILL at spread points of a transfer and of a render into an existing --out; the next run cleans up after it
#  - SIGTERM and SIGINT: a clean stop, exit 143 / 130, partial outputs removed
#  - two transfers into one --out at once: the second is refused with one line, the first completes whole
#  - a full disk (a small tmpfs this test mounts): one line naming the file and "No space left on device"
#  - a read-only --out parent (the tmpfs remounted read-only) and an --out parent removed during the run
#  - no Vulkan driver that loads (VK_DRIVER_FILES naming none); SIGKILL of a batch, resumed
#  - a device heap too small for the rig and a device lost mid-render (VK_LAYER_FACSMAP_fault)
# It mounts (needs root, as CI has) and unmounts exactly what it mounted.
# Usage: faults_test.sh FACSMAP SOURCE_TREE WORK
set -euo pipefail
facsmap="$1" tree="$2" work="$3"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source "$tree/tests/batch/batch_inputs.sh"
data="${FACSMAP_DATA:-$tree/../shared/data}"
[[ -d "$data/ict-facekit" ]] || { echo "FAIL: shared data not found at $data" >&2; exit 1; }
fail() { echo "FAIL: $*" >&2; exit 1; }
calc() { awk "BEGIN { print $* }"; }
mounted=()
cleanup() {
  for m in "${mounted[@]}"; do umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || true; done
}
trap cleanup EXIT
for m in "$work"/mnt-*; do mountpoint -q "$m" 2>/dev/null && umount "$m"; done # a killed earlier run's
rm -rf "$work" && mkdir -p "$work"
set -m # background jobs in their own process groups: SIGINT reaches them (a plain script's jobs ignore it)

batch_inputs "$work/in" 1 "$facsmap" "$data" "$tree"
transfer_args=(transfer --source-neutral "$data/ict-facekit/generic_neutral_mesh.obj"
  --source-shapes "$work/in/source/shapes" --source-landmarks "$tree/data/landmarks/ict_neutral.json"
  --template-region 0-11247 --target "$work/in/targets/t1.obj"
  --target-landmarks "$tree/data/landmarks/ict_neutral.json" --threads 2)
render_args=(render "$work/good/rig.facsrig" --recipe happiness --size 96x96 --samples 1)

digest() { (cd "$1" && find . -type f -print0 | sort -z | xargs -0 md5sum); }
# The same without report.json, whose timings differ from run to run: what a rerun must reproduce.
results() { digest "$1" | grep -v ' ./report.json$'; }
# The refusal of a run: stderr carries the progress lines, then exactly one "facsmap: ..." line, the last.
refusal() { [[ $(grep -c '^facsmap: ' "$1") -eq 1 ]] && tail -1 "$1" | grep -q "^facsmap: .*$2"; }
# Partial outputs of --out $1 left in its parent or inside it.
leftovers() {
  local out="$1" parent name
  parent="$(dirname "$out")" name="$(basename "$out")"
  find "$parent" -maxdepth 1 \( -name ".$name.partial-*" -o -name ".$name.lock" -o -name "$name.tmp-*" \) -print
  [[ -d "$out" ]] && find "$out" -name '*.tmp-*' -print
  return 0
}
# Runs facsmap in the background, sends signal $1 after $2 seconds, waits; its exit status goes to $rc. (Not in a
# command substitution: a subshell has no job control, and its background jobs would ignore SIGINT.)
killed_after() {
  local signal="$1" delay="$2"
  shift 2
  "$facsmap" "$@" >/dev/null 2>"$work/killed.err" &
  local pid=$!
  sleep "$delay"
  kill "-$signal" "$pid" 2>/dev/null || true
  rc=0
  wait "$pid" || rc=$?
}

# The reference outputs, and how long each run takes.
"$facsmap" "${transfer_args[@]}" --out "$work/good" >/dev/null 2>&1 || fail "the reference transfer failed"
# Timed warm (the first run reads the source from a cold cache): the signals below are sent at fractions of this.
start=$(date +%s.%N)
"$facsmap" "${transfer_args[@]}" --out "$work/good_again" >/dev/null 2>&1 || fail "the second reference transfer failed"
transfer_s=$(calc "$(date +%s.%N) - $start")
rm -rf "$work/good_again"
good="$(digest "$work/good")" good_results="$(results "$work/good")"
start=$(date +%s.%N)
"$facsmap" "${render_args[@]}" --out "$work/frames" >/dev/null 2>&1 || fail "the reference render failed"
render_s=$(calc "$(date +%s.%N) - $start")
frames="$(digest "$work/frames")"
echo "reference: transfer ${transfer_s} s, render ${render_s} s" >&2

# SIGKILL at five points spread over each run: the earlier output is untouched; the next run removes what the killed
# one left and gives the same bytes.
faults=0 killed=0
for k in 1 2 3 4 5; do
  cp -a "$work/good" "$work/kill_t"
  d=$(calc "$transfer_s * $k / 6")
  killed_after KILL "$d" "${transfer_args[@]}" --out "$work/kill_t"
  # Killed: the earlier output untouched. Finished before the signal (a fast minute): the new output, whole.
  if [[ $rc == 137 ]]; then
    [[ "$(digest "$work/kill_t")" == "$good" ]] || fail "SIGKILL of transfer after ${d} s changed the earlier output"
    killed=$((killed + 1))
  else
    [[ $rc == 0 && "$(results "$work/kill_t")" == "$good_results" ]] || fail "transfer (rc $rc) before the SIGKILL: not whole"
  fi
  "$facsmap" "${transfer_args[@]}" --out "$work/kill_t" >/dev/null 2>&1 || fail "the rerun after SIGKILL failed"
  [[ "$(results "$work/kill_t")" == "$good_results" ]] || fail "the rerun after SIGKILL differs"
  [[ -z "$(leftovers "$work/kill_t")" ]] || fail "the rerun left: $(leftovers "$work/kill_t")"
  rm -rf "$work/kill_t"
  cp -a "$work/frames" "$work/kill_r"
  d=$(calc "$render_s * $k / 6")
  killed_after KILL "$d" "${render_args[@]}" --out "$work/kill_r"
  [[ "$(digest "$work/kill_r")" == "$frames" ]] || fail "SIGKILL of render after ${d} s changed the earlier frames (rc $rc)"
  [[ $rc != 137 ]] || killed=$((killed + 1))
  "$facsmap" "${render_args[@]}" --out "$work/kill_r" >/dev/null 2>&1 || fail "the render rerun after SIGKILL failed"
  [[ "$(digest "$work/kill_r")" == "$frames" && -z "$(leftovers "$work/kill_r")" ]] || fail "the render rerun after SIGKILL differs or left files"
  rm -rf "$work/kill_r"
  faults=$((faults + 2))
done

# SIGTERM and SIGINT: exit 128 + signal, one line saying so, nothing partial left, the earlier output untouched.
for signal in TERM INT; do
  expected=$([[ $signal == TERM ]] && echo 143 || echo 130)
  for part in 1 3; do
    cp -a "$work/good" "$work/stop"
    d=$(calc "$transfer_s * $part / 6")
    killed_after "$signal" "$d" "${transfer_args[@]}" --out "$work/stop"
    [[ $rc == "$expected" ]] || fail "SIG$signal of transfer after ${d} s: exit $rc, expected $expected"
    grep -q "stopped by SIG$signal" "$work/killed.err" || fail "SIG$signal: no message: $(cat "$work/killed.err")"
    [[ "$(digest "$work/stop")" == "$good" ]] || fail "SIG$signal of transfer changed the earlier output"
    [[ -z "$(leftovers "$work/stop")" ]] || fail "SIG$signal left: $(leftovers "$work/stop")"
    rm -rf "$work/stop"
    faults=$((faults + 1))
  done
  killed_after "$signal" "$(calc "$render_s / 3")" "${render_args[@]}" --out "$work/stop_r"
  [[ $rc == "$expected" && ! -e "$work/stop_r" && -z "$(leftovers "$work/stop_r")" ]] ||
    fail "SIG$signal of a render into a new --out: exit $rc, left: $(ls -A "$work")"
  faults=$((faults + 1))
done
# A batch stopped by SIGTERM (as Slurm stops a task) resumes to the same bytes.
batch_inputs "$work/bin" 2 "$facsmap" "$data" "$tree"
"$facsmap" batch "$work/bin/manifest.json" --out "$work/batch_clean" >/dev/null 2>&1 || fail "the clean batch failed"
killed_after TERM "$transfer_s" batch "$work/bin/manifest.json" --out "$work/batch_stop"
[[ $rc == 143 ]] || fail "SIGTERM of a batch: exit $rc, expected 143"
"$facsmap" batch "$work/bin/manifest.json" --out "$work/batch_stop" >/dev/null 2>&1 || fail "the batch rerun failed"
diff <(tree_digest "$work/batch_clean") <(tree_digest "$work/batch_stop") >&2 || fail "the resumed batch differs"
faults=$((faults + 1))

# Two transfers into one --out: the second is refused at once, the first completes whole.
"$facsmap" "${transfer_args[@]}" --out "$work/twice" >/dev/null 2>&1 &
first=$!
for _ in $(seq 100); do [[ -e "$work/.twice.lock" ]] && break; sleep 0.05; done
[[ -e "$work/.twice.lock" ]] || fail "the first transfer took no lock"
if "$facsmap" "${transfer_args[@]}" --out "$work/twice" >/dev/null 2>"$work/second.err"; then
  fail "a second transfer into a locked --out succeeded"
fi
refusal "$work/second.err" "twice: another facsmap process is writing it" ||
  fail "the second transfer's refusal: $(tail -1 "$work/second.err")"
wait "$first" || fail "the first transfer failed beside the refused one"
[[ "$(results "$work/twice")" == "$good_results" && -z "$(leftovers "$work/twice")" ]] ||
  fail "the first transfer's output is not whole"
faults=$((faults + 1))

# A full disk: a tmpfs with room for one transfer's output but not for a second beside it.
size_kb=$(du -sk "$work/good" | cut -f1)
mkdir -p "$work/mnt-full"
mount -t tmpfs -o size=$((size_kb * 3 / 2))k tmpfs "$work/mnt-full" || fail "cannot mount a tmpfs (the test needs root)"
mounted+=("$work/mnt-full")
"$facsmap" "${transfer_args[@]}" --out "$work/mnt-full/out" >/dev/null 2>&1 || fail "the transfer onto the tmpfs failed"
before="$(digest "$work/mnt-full/out")"
if "$facsmap" "${transfer_args[@]}" --out "$work/mnt-full/out" >/dev/null 2>"$work/full.err"; then
  fail "a transfer onto a full disk succeeded"
fi
refusal "$work/full.err" "mnt-full/.*No space left on device" ||
  fail "the full-disk message: $(tail -1 "$work/full.err")"
[[ "$(digest "$work/mnt-full/out")" == "$before" && -z "$(leftovers "$work/mnt-full/out")" ]] ||
  fail "the full disk changed the earlier output or left partials: $(ls -A "$work/mnt-full")"
faults=$((faults + 1))

# A read-only parent: refused with one line, the earlier output untouched.
mount -o remount,ro "$work/mnt-full" || fail "cannot remount the tmpfs read-only"
if "$facsmap" "${transfer_args[@]}" --out "$work/mnt-full/new" >/dev/null 2>"$work/ro.err"; then
  fail "a transfer into a read-only directory succeeded"
fi
refusal "$work/ro.err" "mnt-full/.*Read-only file system" ||
  fail "the read-only message: $(tail -1 "$work/ro.err")"
[[ "$(digest "$work/mnt-full/out")" == "$before" ]] || fail "the read-only run changed the earlier output"
umount "$work/mnt-full" && mounted=()
faults=$((faults + 1))

# The --out parent removed while the transfer runs: one line, no crash.
mkdir -p "$work/gone/sub"
"$facsmap" "${transfer_args[@]}" --out "$work/gone/sub/out" >/dev/null 2>"$work/gone.err" &
pid=$!
sleep "$(calc "$transfer_s / 2")"
rm -rf "$work/gone"
rc=0
wait "$pid" || rc=$?
[[ $rc == 1 ]] && refusal "$work/gone.err" "gone/sub" ||
  fail "the vanished parent: exit $rc, $(tail -1 "$work/gone.err")"
faults=$((faults + 1))

# No Vulkan driver the loader can load: the render says what to install, and writes nothing. (Without validation:
# with it on, the loader's own complaints about the missing files come through the debug messenger first.)
if env -u FACSMAP_VALIDATION VK_DRIVER_FILES=/nonexistent.json VK_ICD_FILENAMES=/nonexistent.json "$facsmap" "${render_args[@]}" \
  --out "$work/no_driver" >/dev/null 2>"$work/driver.err"; then
  fail "a render without a Vulkan driver succeeded"
fi
refusal "$work/driver.err" "no Vulkan driver found: install one (Debian: mesa-vulkan-drivers" ||
  fail "the missing-driver message: $(tail -1 "$work/driver.err")"
[[ ! -e "$work/no_driver" && -z "$(leftovers "$work/no_driver")" ]] || fail "a render without a driver left output"
faults=$((faults + 1))

# GPU faults injected by VK_LAYER_FACSMAP_fault (tests/engine/fault_layer) between facsmap and lavapipe: a device
# heap too small for the rig, and the device lost during the render. One line each, naming the sizes or the loss;
# the earlier frames untouched, nothing partial left. (Without validation, as above: the loader reports the added
# layer through the debug messenger.)
layer_dir="${FACSMAP_FAULT_LAYER_DIR:?the folder of the fault layer, which ctest sets}"
[[ -f "$layer_dir/VkLayer_facsmap_fault.json" ]] || fail "the fault layer is not built in $layer_dir"
gpu_fault() {
  local name="$1" setting="$2" expected="$3"
  cp -a "$work/frames" "$work/$name"
  if env -u FACSMAP_VALIDATION VK_ADD_LAYER_PATH="$layer_dir" VK_INSTANCE_LAYERS=VK_LAYER_FACSMAP_fault "$setting" \
    "$facsmap" "${render_args[@]}" --out "$work/$name" >/dev/null 2>"$work/$name.err"; then
    fail "a render under $setting succeeded"
  fi
  refusal "$work/$name.err" "$expected" || fail "$setting: $(tail -1 "$work/$name.err")"
  [[ "$(digest "$work/$name")" == "$frames" && -z "$(leftovers "$work/$name")" ]] ||
    fail "$setting changed the earlier frames or left partial output"
  faults=$((faults + 1))
}
gpu_fault gpu_memory FACSMAP_FAULT_DEVICE_MEMORY_BYTES=262144 \
  "the player of a rig of .* does not fit: out of device memory: .*heap holds 256.0 KiB"
gpu_fault gpu_lost FACSMAP_FAULT_LOSE_DEVICE_AFTER_SUBMITS=30 "the Vulkan device was lost while submitting a frame"


rm -rf "$work/batch_stop"
killed_after KILL "$transfer_s" batch "$work/bin/manifest.json" --out "$work/batch_stop"
"$facsmap" batch "$work/bin/manifest.json" --out "$work/batch_stop" >/dev/null 2>&1 || fail "the batch rerun after SIGKILL failed"
diff <(tree_digest "$work/batch_clean") <(tree_digest "$work/batch_stop") >&2 || fail "the batch resumed after SIGKILL differs"
[[ -z "$(find "$work/batch_stop" -name '.*partial-*' -o -name '*.tmp-*' -o -name '.*.lock')" ]] ||
  fail "the resumed batch left partial outputs"
faults=$((faults + 1))

echo "faults: $faults injected ($killed of the 10 SIGKILLs hit a running process), every earlier output intact, every rerun whole" >&2
