#!/bin/bash
# Installs every Debian package groundfusion needs to build, test and run.
# Idempotent: when everything is present it returns in about a second, and
# `apt-get update` runs only when a package is missing.
set -eo pipefail

PACKAGES=(
  build-essential cmake catkin catkin-tools python3-catkin-pkg ros-base-dev rosbash rosout
  python3-roslaunch python3-rosmaster python3-rostest python3-rosunit librostest-dev libgtest-dev
  libroscpp-dev python3-rospy ros-message-generation ros-message-runtime python3-genmsg python3-genpy
  python3-gencpp libnodelet-dev libnodeletlib-dev libnodeletlib-tools python3-nodelet
  libactionlib-dev python3-actionlib ros-actionlib-msgs libactionlib-msgs-dev python3-actionlib-msgs
  python3-actionlib-tools libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  python3-rosbag librosbag-dev libtf2-ros-dev python3-tf2-ros tf2-tools libtf2-geometry-msgs-dev
  libmessage-filters-dev python3-message-filters libimage-transport-dev image-transport-tools
  libcv-bridge-dev ros-sensor-msgs libsensor-msgs-dev python3-sensor-msgs ros-nav-msgs libnav-msgs-dev
  python3-nav-msgs ros-geometry-msgs libgeometry-msgs-dev python3-geometry-msgs ros-std-msgs
  python3-std-msgs ros-std-srvs libstd-srvs-dev python3-std-srvs python3-rostopic python3-rosnode python3-rosservice
  python3-rosparam python3-rosmsg ros-visualization-msgs libvisualization-msgs-dev
  ros-diagnostic-msgs libdiagnostic-msgs-dev python3-diagnostic-msgs libdiagnostic-updater-dev
  topic-tools python3-topic-tools ros-topic-tools-srvs
  rviz librviz-dev liboctomap-dev octomap-tools libopenni2-dev libfreenect-dev libpcl-dev libpcl-conversions-dev
  libopencv-dev libopencv-contrib-dev libeigen3-dev libceres-dev libyaml-cpp-dev
  python3-numpy python3-scipy python3-yaml python3-matplotlib python3-pil python3-venv
  xvfb x11-apps imagemagick
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "[install_deps] all ${#PACKAGES[@]} Debian packages present"
  exit 0
fi

echo "[install_deps] installing ${#missing[@]} missing Debian packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "[install_deps] done"
