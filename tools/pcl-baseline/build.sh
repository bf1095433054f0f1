#!/usr/bin/env bash
# Builds the PCL baseline (issue 17's "pilepose against PCL" ratio) against Debian's PCL:
#   sudo apt install libpcl-dev && tools/pcl-baseline/build.sh [OUT]   (OUT: /tmp/pcl-baseline)
set -euo pipefail
out=${1:-/tmp/pcl-baseline}
here=$(dirname "$0")
g++ -O2 -DNDEBUG -std=c++17 -o "$out" "$here/pcl_baseline.cpp" \
    $(pkg-config --cflags --libs pcl_features pcl_segmentation pcl_filters pcl_search pcl_kdtree \
        pcl_sample_consensus pcl_common)
echo "$out"
