#include <cmath>
#include <fstream>
#include <string>

#include "volumes.hpp"

namespace voxrig::bench {

double peak_memory_mib() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

void reset_peak_memory() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
}

const Mask& skull_like() {
  static const Mask m = [] {
    Geometry g;
    g.dims = {256, 256, 108};
    g.spacing = {0.957, 0.957, 1.5};
    Mask s(g);
    for (int k = 0; k < 108; ++k)
      for (int j = 0; j < 256; ++j)
        for (int i = 0; i < 256; ++i) {
          const double x = (i - 128) * 0.957, y = (j - 120) * 0.957, z = (k - 40) * 1.5;
          const double outer = std::pow(x / 92, 2) + std::pow(y / 110, 2) + std::pow(z / 95, 2);
          const double t = 2.5 + 1.5 * std::sin(0.05 * x) * std::cos(0.04 * y);  // shell thickness, voxels
          const double inner = std::pow(x / (92 - t * 0.957), 2) + std::pow(y / (110 - t * 0.957), 2) +
                               std::pow(z / (95 - t * 1.5), 2);
          const bool shell = outer < 1 && inner >= 1 && z > -45;
          const bool jaw = std::abs(std::hypot(x / 60, (y + 40) / 70) - 1) < 0.05 && z > -58 && z < -40;
          s(i, j, k) = shell || jaw;
        }
    return s;
  }();
  return m;
}

}  // namespace voxrig::bench
