#!/usr/bin/env bash
# The install test: builds the package with testing and the benchmarks off, installs it into a
# temporary prefix, then checks from a shell that sources ONLY that prefix's setup.bash that
#   - every nodelet type of the installed plugin XMLs loads into a manager (and a standalone node starts),
#   - the CLI segments a generated scene (tabletop_make_scene, tabletop_segment),
#   - tabletop.launch on a file source (demo.launch) publishes objects,
#   - a downstream catkin package finds tabletop_segmentation, links tabletop_core and runs the pipeline.
# Writes one JUnit test case per check into RESULT_XML (read by scripts/test_summary.py).
#   test_install.sh SOURCE_DIR BUILD_DIR RESULT_XML
# BUILD_DIR is kept between runs (an incremental rebuild is cheap); put it at the same depth as the
# main build so that ccache (base_dir /work) reuses the main build's objects. The prefix and
# everything else go to a temporary directory that is removed at the end (TABLETOP_KEEP_INSTALL_TEST=1
# keeps it).
set -uo pipefail
src=$(cd "$1" && pwd)
build=$2
result=$3
mkdir -p "$build" "$(dirname "$result")"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/tabletop_install_test.XXXXXX")
prefix=$tmp/install
export PATH=/usr/bin:/bin:$PATH

cases=()   # pre-formatted <testcase> elements
failed_any=0

roscore_group=""
cleanup()
{
  if [ -n "$roscore_group" ]; then
    kill -INT -- "-$roscore_group" 2>/dev/null
    for _ in $(seq 1 20); do kill -0 -- "-$roscore_group" 2>/dev/null || break; sleep 0.5; done
    kill -KILL -- "-$roscore_group" 2>/dev/null
    wait "$roscore_group" 2>/dev/null
  fi
  if [ "${TABLETOP_KEEP_INSTALL_TEST:-0}" != 1 ]; then rm -rf "$tmp"; else echo "kept $tmp"; fi
}
trap cleanup EXIT

xml_escape()
{
  sed -e 's/&/\&amp;/g' -e 's/</\&lt;/g' -e 's/>/\&gt;/g' -e 's/"/\&quot;/g' | tr -cd '\11\12\15\40-\176'
}

# record NAME SECONDS STATUS(pass|fail|skip) LOGFILE
record()
{
  local name=$1 secs=$2 status=$3 log=$4 body=""
  case $status in
    fail)
      failed_any=1
      body="<failure message=\"$name failed\">$(tail -n 40 "$log" 2>/dev/null | xml_escape)</failure>"
      echo "[  FAILED  ] install.$name (${secs} s); last lines of $log:"
      tail -n 20 "$log" | sed 's/^/    /'
      ;;
    skip)
      body="<skipped message=\"$(head -c 300 "$log" | xml_escape)\"/>"
      echo "[ SKIPPED  ] install.$name"
      ;;
    *) echo "[       OK ] install.$name (${secs} s)" ;;
  esac
  cases+=("<testcase classname=\"install\" name=\"$name\" time=\"$secs\">$body</testcase>")
}

write_results()
{
  local n=${#cases[@]} nfail
  nfail=$(printf '%s\n' "${cases[@]}" | grep -c "<failure" || true)
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo "<testsuite name=\"install\" tests=\"$n\" failures=\"$nfail\" errors=\"0\">"
    printf '%s\n' "${cases[@]}"
    echo "</testsuite>"
  } >"$result"
}

# run_step NAME COMMAND...: runs COMMAND with its output in $tmp/NAME.log and records the result.
run_step()
{
  local name=$1
  shift
  local log=$tmp/$name.log start=$SECONDS
  echo "[ RUN      ] install.$name"
  if "$@" >"$log" 2>&1; then record "$name" $((SECONDS - start)) pass "$log"; return 0; fi
  record "$name" $((SECONDS - start)) fail "$log"
  return 1
}

# in_install SCRIPT: runs bash SCRIPT in an environment that has only the install space sourced.
in_install()
{
  env -i HOME="$tmp/home" PATH=/usr/bin:/bin LANG=C.UTF-8 ROS_HOME="$tmp/ros_home" \
    ROS_MASTER_URI="http://localhost:$port" TMP_DIR="$tmp" PREFIX="$prefix" \
    bash --noprofile --norc -c "source '$prefix/setup.bash' && set -euo pipefail && $1"
}

free_port()
{
  /usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

mkdir -p "$tmp/home" "$tmp/ros_home"
port=$(free_port)

# ---- 1. configure, build, install (testing and bench off: only what is installed) ----
build_and_install()
{
  # A clean environment: the caller's CMAKE_PREFIX_PATH (run_tests sources the devel space) would
  # make the installed setup.bash chain to that devel space.
  env -i HOME="$HOME" PATH=/usr/bin:/bin LANG=C.UTF-8 \
    cmake -S "$src" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCATKIN_ENABLE_TESTING=OFF -DTABLETOP_BUILD_BENCH=OFF \
    -DCMAKE_INSTALL_PREFIX="$prefix" -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 &&
    env -i HOME="$HOME" PATH=/usr/bin:/bin LANG=C.UTF-8 nice -n 10 cmake --build "$build" -- -j2 --no-print-directory &&
    env -i HOME="$HOME" PATH=/usr/bin:/bin LANG=C.UTF-8 cmake --install "$build" &&
    # rosrun also searches the package folder (skipping only build/) and asks which of two same-named
    # executables to run: this build's copies, in the package folder, must not stay next to the
    # main build's (the next run relinks them).
    find "$build/devel/lib/tabletop_segmentation" -maxdepth 1 -type f -perm -u+x -delete
}
if ! run_step build_install build_and_install; then
  for n in cli nodelets_load standalone_node launch_objects downstream_package; do
    echo "not run: the install failed" >"$tmp/$n.log"
    record "$n" 0 fail "$tmp/$n.log"
  done
  write_results
  exit 1
fi

# ---- 2. a master for the ROS checks ----
# The master alone (no rosout: nothing here reads /rosout), in its own session (setsid; bash execs
# rosmaster), so that ending its group ends it (roscore's children live in sessions of their own).
setsid env -i HOME="$tmp/home" PATH=/usr/bin:/bin LANG=C.UTF-8 ROS_HOME="$tmp/ros_home" \
  bash --noprofile --norc -c "source '$prefix/setup.bash' && exec rosmaster --core -p $port" >"$tmp/roscore.log" 2>&1 &
roscore_group=$!
wait_master()
{
  in_install 'set +e; for i in $(seq 1 60); do rostopic list >/dev/null 2>&1 && exit 0; sleep 0.5; done; echo "no master"; exit 1'
}
scene=$tmp/scene.pcd

# ---- 3. the CLI on a generated scene ----
cli()
{
  in_install "
    rosrun tabletop_segmentation tabletop_make_scene --seed 5 --output '$scene'
    rosrun tabletop_segmentation tabletop_segment --input '$scene' --output '$tmp/labels.pcd' --objects '$tmp/objects.json'
    test -s '$tmp/labels.pcd'
    n=\$(grep -c '\"label\"' '$tmp/objects.json' || true)
    echo \"objects: \$n\"
    test \"\$n\" -ge 1"
}
run_step cli cli

# ---- 4. every nodelet type into one manager ----
nodelets_load()
{
  wait_master || return 1
  in_install '
    set +e  # polls below fail until the nodes are up; the result is checked at the end
    types=$(sed -n "s/.*<class name=\"\([^\"]*\)\".*/\1/p" "$PREFIX"/share/tabletop_segmentation/*plugins.xml)
    [ -n "$types" ] || { echo "no nodelet type in the installed plugin XMLs"; exit 1; }
    rosrun nodelet nodelet manager __name:=install_test_manager &
    manager=$!
    trap "kill \$(jobs -p) 2>/dev/null; wait" EXIT
    for i in $(seq 1 60); do rosservice list 2>/dev/null | grep -q /install_test_manager/list && break; sleep 0.5; done
    i=0
    for t in $types; do
      i=$((i + 1))
      name=n$i
      # Only what each type needs: a stage refuses keys that are not its parameters.
      case $t in
        */CloudFileSource) rosparam set /$name/file "'"$scene"'" ;;
        */CloudTransformer) rosparam set /$name/target_frame base_link ;;
        */CloudAccumulator) rosparam set /$name/target_frame base_link; rosparam set /$name/fixed_frame base_link ;;
        */Step) rosparam set /$name/step_type clusters ;;
      esac
      rosrun nodelet nodelet load $t /install_test_manager __name:=$name --no-bond &
    done
    loaded=0
    for k in $(seq 1 120); do
      loaded=$(rosservice call /install_test_manager/list 2>/dev/null | grep -o "/n[0-9]*" | sort -u | wc -l)
      [ "$loaded" -ge "$i" ] && break
      sleep 0.5
    done
    echo "types: $i, loaded: $loaded"
    rosservice call /install_test_manager/list
    [ "$loaded" -ge "$i" ]'
}
run_step nodelets_load nodelets_load

standalone_node()
{
  wait_master || return 1
  in_install '
    set +e
    rosrun tabletop_segmentation tabletop_voxel_grid __name:=install_test_voxel_grid &
    trap "kill \$(jobs -p) 2>/dev/null; wait" EXIT
    for i in $(seq 1 60); do
      rosservice list 2>/dev/null | grep -q "^/install_test_voxel_grid/set_parameters" && { echo started; exit 0; }
      sleep 0.5
    done
    echo "the standalone voxel grid did not start"; exit 1'
}
run_step standalone_node standalone_node

# ---- 5. tabletop.launch fed by a file source (demo.launch) publishes objects ----
launch_objects()
{
  wait_master || return 1
  in_install '
    set +e
    # Without file:=, demo.launch feeds the generated scene of the package (CloudFileSource generated:7).
    roslaunch tabletop_segmentation demo.launch lazy:=false &
    trap "kill -INT \$(jobs -p) 2>/dev/null; wait" EXIT
    /usr/bin/python3 - <<EOF
import rospy
from tabletop_segmentation.msg import ObjectArray
rospy.init_node("install_test_listener")
deadline = rospy.Time.now() + rospy.Duration(90)
while not rospy.is_shutdown():
    m = rospy.wait_for_message("/tabletop/objects", ObjectArray, timeout=90)
    print("objects: %d, status: %s" % (len(m.objects), m.status))
    if m.objects:
        break
    if rospy.Time.now() > deadline:
        raise SystemExit("no objects")
EOF'
}
run_step launch_objects launch_objects

# ---- 6. a downstream catkin package that links tabletop_core and runs the pipeline ----
downstream_package()
{
  test -s "$scene" || { echo "no scene (the cli step failed)"; return 1; }
  local pkg=$tmp/downstream/src/tabletop_downstream
  mkdir -p "$pkg"
  cat >"$pkg/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="3">
  <name>tabletop_downstream</name>
  <version>0.0.1</version>
  <description>Install test: a package that uses tabletop_segmentation's core.</description>
  <maintainer email="dev@tabletop-segmentation.invalid">install test</maintainer>
  <license>BSD</license>
  <buildtool_depend>catkin</buildtool_depend>
  <depend>tabletop_segmentation</depend>
</package>
EOF
  cat >"$pkg/CMakeLists.txt" <<'EOF'
cmake_minimum_required(VERSION 3.16)
project(tabletop_downstream)
set(CMAKE_CXX_STANDARD 17)
find_package(catkin REQUIRED COMPONENTS tabletop_segmentation)
catkin_package()
include_directories(${catkin_INCLUDE_DIRS})
add_executable(downstream main.cpp)
target_link_libraries(downstream ${catkin_LIBRARIES})
EOF
  cat >"$pkg/main.cpp" <<'EOF'
#include <tabletop_segmentation/pipeline.h>
#include <tabletop_segmentation/params.h>
#include <tabletop_segmentation/ObjectArray.h>

#include <pcl/io/pcd_io.h>

#include <iostream>

int main(int argc, char** argv)
{
  if (argc != 2) return 2;
  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  if (pcl::io::loadPCDFile(argv[1], cloud) != 0) return 3;
  tabletop::TabletopPipeline pipeline;
  tabletop::PipelineResult<pcl::PointXYZRGB> result;
  pipeline.process(cloud, result);
  tabletop_segmentation::ObjectArray msg;  // the generated messages are installed too
  std::cout << "status " << result.status << ", objects " << result.objects.size() << std::endl;
  return result.objects.empty() ? 1 : 0;
}
EOF
  in_install "
    cmake -S '$pkg' -B '$tmp/downstream/build' -DPYTHON_EXECUTABLE=/usr/bin/python3 -DCATKIN_ENABLE_TESTING=OFF
    cmake --build '$tmp/downstream/build' -- -j2
    '$tmp/downstream/build/devel/lib/tabletop_downstream/downstream' '$scene'"
}
run_step downstream_package downstream_package

write_results
exit $failed_any
