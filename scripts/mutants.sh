#!/usr/bin/env bash
# Mutation check of the test suite: applies each deliberate bug below, one at a time, to a
# scratch copy of this tree, rebuilds only the targets its tests need (one build dir, ccache),
# runs only the tests that should catch it and reports whether they did. A mutant is caught
# when its tests fail. Not part of CI (minutes per mutant); the last result is in
# docs/reliability.md.
# Usage: scripts/mutants.sh [--scratch DIR] [--list] [NAME...]   (default scratch: /tmp/hfsd_mutants)
# Exit: 0 every mutant caught, 1 one survived (or the unmutated tree failed its tests), 2 usage.
set -euo pipefail
export PATH=/usr/bin:/bin:/usr/sbin:/sbin:$PATH
cd "$(dirname "$0")/.."
exec /usr/bin/python3 - "$PWD" "$@" <<'PY'
import filecmp, os, shutil, signal, socket, subprocess, sys, time

# name: what the bug breaks; edits: (file, text, replacement), each text found exactly once;
# build: targets; tests: (executable, gtest filter); ros: the tests need a ROS master.
MAX_POINTS_CHECK = (
    "  if (cloud.size() > static_cast<std::size_t>(params.max_points)) {\n"
    "    throw InvalidInput(\"cloud of \" + std::to_string(cloud.width) + \" x \" + std::to_string(cloud.height) + \" = \" +\n"
    "                       std::to_string(cloud.size()) + \" points exceeds max_points \" +\n"
    "                       std::to_string(params.max_points));\n"
    "  }\n")
RESIZE = "  out.point_pixel.resize(cloud.size());\n"

def nodelet(name, what, path, old, new, test):
    """A mutant of the nodelet caught by a test of test_ros_nodelet (in-process, own master)."""
    return dict(name=name, what=what, edits=[(path, old, new)], build=["test_ros_nodelet"],
                tests=[("test_ros_nodelet", test)], ros=True)

def core(name, what, edits, target, test):
    """A mutant caught by a gtest of `target`."""
    return dict(name=name, what=what, edits=edits, build=[target], tests=[(target, test)])

# name: what the bug breaks; edits: (file, text, replacement), each text found exactly once;
# build: targets; tests: (executable, gtest filter); ros: the tests need a ROS master.
MUTANTS = [
    core("max_points_after_alloc",
         "the max_points check moved below point_pixel.resize() (the buffer allocated before the refusal)",
         [("src/core/range_image.cpp", MAX_POINTS_CHECK, ""),
          ("src/core/range_image.cpp", RESIZE, RESIZE + MAX_POINTS_CHECK)],
         "test_alloc", "Allocations.CloudOverMaxPoints*"),
    nodelet("normals_without_subscriber", "wanted() says normals are wanted with nobody subscribed",
            "src/ros/free_space_nodelet.cpp", "w.normals = normals_pub_.getNumSubscribers() > 0;", "w.normals = true;",
            "FreeSpaceNodelet.AnOutputWithoutASubscriberIsNotBuilt"),
    nodelet("grid_copied", "the free_space_grid published by value (a copy) instead of its shared pointer",
            "src/ros/free_space_nodelet.cpp", "if (o.grid) grid_pub_.publish(o.grid);",
            "if (o.grid) grid_pub_.publish(*o.grid);", "FreeSpaceNodelet.EveryOutputIsZeroCopy"),
    nodelet("input_rate_zero", "diagnostics report an input rate of 0", "src/ros/nodelet_diagnostics.cpp",
            'stat.addf("input rate (Hz)", "%.2f", rate);', 'stat.addf("input rate (Hz)", "%.2f", 0.0);',
            "FreeSpaceNodelet.CloudOverMaxPointsIsRefusedAndDiagnosticsShowWhatCame"),
    nodelet("last_problem_empty", "diagnostics report no last problem", "src/ros/nodelet_diagnostics.cpp",
            'stat.add("last problem", last_problem_);', 'stat.add("last problem", std::string());',
            "FreeSpaceNodelet.CloudOverMaxPointsIsRefusedAndDiagnosticsShowWhatCame"),
    core("ground_not_recycled", "the ground cloud made anew per cloud instead of taken from its pool",
         [("src/ros/nodelet_outputs.cpp", "out.ground = take(pools.ground, want.ground);",
           "out.ground = want.ground ? boost::make_shared<sensor_msgs::PointCloud2>() : nullptr;")],
         "test_output_pool", "OutputPool.NoAllocationPerCloud*"),
    core("gradient_b_removed", "rule (b) without its gradient check (portable and AVX-512 paths)",
         [("src/core/local_walk.cpp", "* normal_ok * gradient_ok;", "* normal_ok;"),
          ("src/core/local_walk.cpp", "static_cast<__mmask16>(normal_ok & gradient_ok & b_in)",
           "static_cast<__mmask16>(normal_ok & b_in)")],
         "test_local", "LocalSim.ThinPole*"),
    core("consensus_removed", "the consensus stage not run",
         [("src/core/local_method.cpp", "    consensusGround();\n", "")], "test_local", "LocalSim.Consensus*"),
    core("reflection_rule_removed",
         "no point is taken for a reflection below the ground (portable and AVX-512 paths)",
         [("src/core/local_walk.cpp", "const float deep = dz < -(q.refl + grow) ? q.refl_on : 0.0F;",
           "const float deep = 0.0F;"),
          ("src/core/local_walk.cpp", "const __mmask16 refl_on = q.refl_on != 0.0F ? 0xFFFF : 0;",
           "const __mmask16 refl_on = 0;")],
         "test_local", "LocalSim.Reflections*"),
    nodelet("fusion_grid_not_waited_for",
            "the fusion nodelet fuses a grid without waiting for its transform (no tf queue)",
            "src/ros/grid_fusion_nodelet.cpp", "filters_[k]->add(m);", "onGrid(k, m);", "GridFusionNodelet.*"),
]

root = sys.argv[1]
args = sys.argv[2:]
scratch = "/tmp/hfsd_mutants"
if args[:1] == ["--scratch"] and len(args) >= 2:
    scratch, args = os.path.abspath(args[1]), args[2:]
if args[:1] == ["--list"]:
    for m in MUTANTS:
        print(f"{m['name']}: {m['what']}")
    sys.exit(0)
if any(a.startswith("-") for a in args):
    print(__doc__ or "usage: scripts/mutants.sh [--scratch DIR] [--list] [NAME...]", file=sys.stderr)
    sys.exit(2)
names = {m["name"] for m in MUTANTS}
unknown = [a for a in args if a not in names]
if unknown:
    print(f"mutants: unknown mutant {', '.join(unknown)} (known: {', '.join(sorted(names))})", file=sys.stderr)
    sys.exit(2)
chosen = [m for m in MUTANTS if not args or m["name"] in args]

# The scratch tree: this tree's tracked and untracked (not ignored) files, build/ inside it,
# so that ccache (CCACHE_BASEDIR = the scratch tree) sees the same relative paths as in a
# build/ of this tree.
tree = os.path.join(scratch, "hfsd")
build = os.path.join(tree, "build")
os.makedirs(tree, exist_ok=True)
files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=root, check=True,
                       capture_output=True).stdout
for rel in files.decode().split("\0"):
    src, dst = os.path.join(root, rel), os.path.join(tree, rel)
    if not rel or not os.path.isfile(src):
        continue
    # only what differs is copied: the rest keeps its mtime, and make rebuilds only that
    if not (os.path.exists(dst) and filecmp.cmp(src, dst, shallow=False)):
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copy2(src, dst)
        os.utime(dst)
env = dict(os.environ, CCACHE_BASEDIR=tree)
log_path = os.path.join(scratch, "mutants.log")
log = open(log_path, "w")

def run(cmd, **kw):
    log.write("$ " + " ".join(cmd) + "\n")
    log.flush()
    return subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, **kw).returncode

if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
    print(f"mutants: configuring {build}", flush=True)
    if run(["cmake", "-S", tree, "-B", build, "-DCMAKE_BUILD_TYPE=Release", "-DPYTHON_EXECUTABLE=/usr/bin/python3",
            "-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DCMAKE_C_COMPILER_LAUNCHER=ccache"], env=env) != 0:
        sys.exit(f"mutants: cmake failed (see {log_path})")

def ros_env():
    out = subprocess.run(["bash", "-c", f"set +u; source {build}/devel/setup.bash && env -0"], check=True,
                         capture_output=True, env=env).stdout
    e = dict(kv.split("=", 1) for kv in out.decode().split("\0") if "=" in kv)
    with socket.socket() as sock:  # a port nobody listens on: our own master, no other run's
        sock.bind(("localhost", 0))
        port = sock.getsockname()[1]
    e["ROS_MASTER_URI"] = f"http://localhost:{port}"
    e["ROS_HOME"] = os.path.join(build, "ros_home")
    return e

def run_tests(m):
    """True when every test of `m` passes."""
    e = ros_env() if m.get("ros") else env
    master = None
    if m.get("ros"):
        port = e["ROS_MASTER_URI"].rsplit(":", 1)[1]
        master = subprocess.Popen(["roscore", "-p", port], stdout=log, stderr=subprocess.STDOUT, env=e,
                                  start_new_session=True)
        # the master answers once it is up (rosnode list fails before)
        for _ in range(300):
            if master.poll() is not None:
                sys.exit(f"mutants: roscore -p {port} ended (see {log_path})")
            if subprocess.run(["rosnode", "list"], env=e, capture_output=True).returncode == 0:
                break
            time.sleep(0.1)  # polls the master's start-up only; no test depends on it
    try:
        ok = True
        for exe, flt in m["tests"]:
            path = os.path.join(build, "devel", "lib", "hfsd", exe)
            ok &= run([path, f"--gtest_filter={flt}"], env=e, timeout=900) == 0
        return ok
    finally:
        if master:
            os.killpg(master.pid, signal.SIGINT)
            master.wait()

def build_targets(m):
    return run(["cmake", "--build", build, "--target", *m["build"], "-j2"], env=env) == 0

def apply(m):
    """Applies the edits of `m`; returns the files' original contents."""
    originals = {}
    for path, old, new in m["edits"]:
        p = os.path.join(tree, path)
        text = open(p).read()
        originals.setdefault(p, text)
        if text.count(old) != 1:
            restore(originals)
            sys.exit(f"mutants: {m['name']}: the text to replace is in {path} {text.count(old)} times, not once")
        open(p, "w").write(text.replace(old, new, 1))
    return originals

def restore(originals):
    for p, text in originals.items():  # the original content, a new mtime: rebuilt (from ccache) next time
        open(p, "w").write(text)

# The unmutated tree must pass every test named below, else a "caught" proves nothing.
targets = sorted({t for m in chosen for t in m["build"]})
print(f"mutants: building {' '.join(targets)} (log: {log_path})", flush=True)
if run(["cmake", "--build", build, "--target", *targets, "-j2"], env=env) != 0:
    sys.exit(f"mutants: the unmutated tree does not build (see {log_path})")
baseline_bad = [m["name"] for m in chosen if not run_tests(m)]
if baseline_bad:
    print(f"mutants: the unmutated tree fails the tests of {', '.join(baseline_bad)} (see {log_path})")
    sys.exit(1)

results = []
for m in chosen:
    t0 = time.monotonic()
    originals = apply(m)
    try:
        if not build_targets(m):
            verdict = "caught (does not build)"
        else:
            verdict = "SURVIVED" if run_tests(m) else "caught"
    finally:
        restore(originals)
    tests = ", ".join(f"{exe} {flt}" for exe, flt in m["tests"])
    results.append((m["name"], verdict))
    print(f"{m['name']}: {verdict} by {tests} ({time.monotonic() - t0:.0f} s): {m['what']}", flush=True)
build_targets(dict(build=targets))  # the scratch build back to the unmutated tree
survived = [n for n, v in results if v == "SURVIVED"]
print(f"mutants: {len(results) - len(survived)} of {len(results)} caught" +
      (f"; survived: {', '.join(survived)}" if survived else ""))
sys.exit(1 if survived else 0)
PY
