// Host side of the VM integration test (tools/vm/run_vm_test.sh):
//   capture_vm_host make-jpegs DIR N W H     writes N distinct ERP JPEG frames for the producer
//   capture_vm_host check-recording REC DIR  replays the recording made in the VM with odgs's
//                                            EuRoC reader and checks it against the fixtures
// Exit 0 on success; prints "ODGS-VM: PASS|FAIL <check>".
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "odgs/capture/error.h"
#include "odgs/capture/euroc.h"
#include "odgs/capture/replay_source.h"

namespace fs = std::filesystem;

static std::vector<char> read_all(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

int main(int argc, char** argv) {
  const std::string mode = argc > 1 ? argv[1] : "";
  try {
    if (mode == "make-jpegs" && argc == 6) {
      const std::string dir = argv[2];
      const int n = std::stoi(argv[3]), w = std::stoi(argv[4]), h = std::stoi(argv[5]);
      fs::create_directories(dir);
      for (int k = 0; k < n; ++k) {
        cv::Mat img(h, w, CV_8UC3);
        for (int y = 0; y < h; ++y)
          for (int x = 0; x < w; ++x)
            img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<uchar>((x + 16 * k) % 256), static_cast<uchar>(y * 255 / h),
                                                static_cast<uchar>((37 * k) % 256));
        cv::putText(img, "odgs " + std::to_string(k), {w / 3, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 3.0, {255, 255, 255}, 5);
        char name[32];
        std::snprintf(name, sizeof name, "%03d.jpg", k);
        if (!cv::imwrite(dir + "/" + name, img, {cv::IMWRITE_JPEG_QUALITY, 80})) return 1;
      }
      return 0;
    }
    if (mode == "check-recording" && argc == 4) {
      const std::string rec = argv[2], fixtures = argv[3];
      std::vector<std::vector<char>> sent;
      for (const auto& e : fs::directory_iterator(fixtures)) sent.push_back(read_all(e.path().string()));
      auto replay = odgs::make_euroc_replay(rec);  // record -> replay through odgs's own reader
      const auto entries = odgs::read_euroc_csv(odgs::find_euroc_camera_dir(rec));
      int frames = 0, identical = 0, erp = 0;
      double last_t = -1;
      bool increasing = true;
      while (auto f = replay->next()) {
        const auto bytes = read_all(entries.at(static_cast<std::size_t>(frames)).path);
        identical += std::find(sent.begin(), sent.end(), bytes) != sent.end() ? 1 : 0;
        erp += f->camera && f->camera->type() == odgs::CameraType::kEquirectangular ? 1 : 0;
        increasing &= f->timestamp > last_t;
        last_t = f->timestamp;
        ++frames;
      }
      const bool ok = frames > 0 && identical == frames && erp == frames && increasing && replay->stats().corrupt == 0;
      std::printf("ODGS-VM: %s host-replay-of-vm-recording: %d frames replayed, %d byte-identical to the fixtures, %d ERP, "
                  "%s timestamps\n",
                  ok ? "PASS" : "FAIL", frames, identical, erp, increasing ? "increasing" : "NON-increasing");
      return ok ? 0 : 1;
    }
  } catch (const odgs::InputError& e) {
    std::printf("ODGS-VM: FAIL %s: %s\n", mode.c_str(), e.what());
    return 1;
  }
  std::fprintf(stderr, "usage: capture_vm_host make-jpegs DIR N W H | check-recording REC FIXTURES\n");
  return 2;
}
