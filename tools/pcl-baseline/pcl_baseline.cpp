// PCL's share of what `pile-eval score` does, on the same XYZ cloud, for issue 17's ratio: normals
// by PCA over a radius, a ground plane by MLESAC, and Euclidean clusters of what is off the plane.
// Not part of the build (PCL is a C++ library of hundreds of packages); build.sh compiles it against
// Debian's libpcl-dev. Prints one JSON line of milliseconds per stage, the best of --repeats runs.
//
//   tools/pcl-baseline/build.sh && /tmp/pcl-baseline CLOUD.xyz --repeats 5
#include <pcl/features/normal_3d.h>
#include <pcl/filters/extract_indices.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Clock = std::chrono::steady_clock;

static double ms_since(Clock::time_point t) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

static bool read_xyz(const char* path, Cloud& cloud) {
    std::ifstream in(path);
    if (!in) return false;
    std::string line;
    while (std::getline(in, line)) {
        if (line.empty() || line[0] == '#') continue;
        for (char& c : line)
            if (c == ',' || c == ';') c = ' ';
        std::istringstream s(line);
        double x, y, z;
        if (s >> x >> y >> z) cloud.push_back(pcl::PointXYZ(float(x), float(y), float(z)));
    }
    return !cloud.empty();
}

int main(int argc, char** argv) {
    if (argc < 2 || !std::strcmp(argv[1], "--help")) {
        std::fprintf(stderr,
                     "usage: pcl-baseline CLOUD.xyz [--repeats N] [--radius M] [--voxel M]\n"
                     "  normals (radius, default 0.4 m), MLESAC plane (0.05 m), Euclidean clusters\n"
                     "  (0.4 m) of the points off it; --voxel M first thins the cloud to one point\n"
                     "  per M-metre voxel (PCL's VoxelGrid), as pilepose's cloud does\n");
        return 2;
    }
    int repeats = 5;
    double radius = 0.4, voxel = 0.0;
    for (int i = 2; i + 1 < argc; i += 2) {
        if (!std::strcmp(argv[i], "--repeats")) repeats = std::atoi(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--radius")) radius = std::atof(argv[i + 1]);
        else if (!std::strcmp(argv[i], "--voxel")) voxel = std::atof(argv[i + 1]);
        else { std::fprintf(stderr, "pcl-baseline: unknown option %s\n", argv[i]); return 2; }
    }
    Cloud::Ptr raw(new Cloud);
    if (!read_xyz(argv[1], *raw)) {
        std::fprintf(stderr, "pcl-baseline: no x y z points read from %s\n", argv[1]);
        return 1;
    }
    double best[5] = {1e300, 1e300, 1e300, 1e300, 1e300};
    size_t n_points = 0, inliers_n = 0, clusters_n = 0;
    for (int r = 0; r < repeats; ++r) {
        auto t0 = Clock::now();
        Cloud::Ptr cloud = raw;
        if (voxel > 0) {
            cloud.reset(new Cloud);
            pcl::VoxelGrid<pcl::PointXYZ> grid;
            grid.setInputCloud(raw);
            grid.setLeafSize(voxel, voxel, voxel);
            grid.filter(*cloud);
        }
        double t_voxel = ms_since(t0);

        auto t1 = Clock::now();
        pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
        pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
        ne.setInputCloud(cloud);
        ne.setSearchMethod(tree);
        ne.setRadiusSearch(radius);
        pcl::PointCloud<pcl::Normal> normals;
        ne.compute(normals);
        double t_normals = ms_since(t1);

        auto t2 = Clock::now();
        pcl::ModelCoefficients coefficients;
        pcl::PointIndices::Ptr inliers(new pcl::PointIndices);
        pcl::SACSegmentation<pcl::PointXYZ> seg;
        seg.setModelType(pcl::SACMODEL_PLANE);
        seg.setMethodType(pcl::SAC_MLESAC);
        seg.setDistanceThreshold(0.05);
        seg.setMaxIterations(200);
        seg.setInputCloud(cloud);
        seg.segment(*inliers, coefficients);
        double t_plane = ms_since(t2);

        auto t3 = Clock::now();
        Cloud::Ptr off(new Cloud);
        pcl::ExtractIndices<pcl::PointXYZ> extract;
        extract.setInputCloud(cloud);
        extract.setIndices(inliers);
        extract.setNegative(true);
        extract.filter(*off);
        pcl::search::KdTree<pcl::PointXYZ>::Ptr off_tree(new pcl::search::KdTree<pcl::PointXYZ>);
        off_tree->setInputCloud(off);
        std::vector<pcl::PointIndices> clusters;
        pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
        ec.setClusterTolerance(0.4);
        ec.setMinClusterSize(10);
        ec.setSearchMethod(off_tree);
        ec.setInputCloud(off);
        ec.extract(clusters);
        double t_clusters = ms_since(t3);

        double times[5] = {t_voxel, t_normals, t_plane, t_clusters,
                           t_voxel + t_normals + t_plane + t_clusters};
        for (int k = 0; k < 5; ++k) best[k] = std::min(best[k], times[k]);
        n_points = cloud->size();
        inliers_n = inliers->indices.size();
        clusters_n = clusters.size();
    }
    std::printf(
        "{\"points_read\": %zu, \"points_used\": %zu, \"plane_inliers\": %zu, \"clusters\": %zu, "
        "\"repeats\": %d, \"best_ms\": {\"voxel_grid\": %.2f, \"normals\": %.2f, \"mlesac\": %.2f, "
        "\"clusters\": %.2f, \"total\": %.2f}}\n",
        raw->size(), n_points, inliers_n, clusters_n, repeats, best[0], best[1], best[2], best[3],
        best[4]);
    return 0;
}
