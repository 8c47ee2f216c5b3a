#include "odgs/capture/v4l2_devices.h"

#include <fcntl.h>
#include <linux/videodev2.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>

#include "odgs/capture/raw_frame.h"

namespace odgs {

namespace {

void enum_intervals(V4l2Sys& sys, int fd, std::uint32_t pixfmt, V4l2FrameSize* size) {
  for (std::uint32_t k = 0; k < 64; ++k) {
    v4l2_frmivalenum iv{};
    iv.index = k;
    iv.pixel_format = pixfmt;
    iv.width = static_cast<std::uint32_t>(size->width);
    iv.height = static_cast<std::uint32_t>(size->height);
    if (sys.ioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &iv) < 0) break;
    if (iv.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
      if (iv.discrete.numerator > 0)
        size->fps.push_back(static_cast<double>(iv.discrete.denominator) / iv.discrete.numerator);
    } else {
      if (iv.stepwise.min.numerator > 0)
        size->fps.push_back(static_cast<double>(iv.stepwise.min.denominator) / iv.stepwise.min.numerator);
      break;
    }
  }
}

void enum_sizes(V4l2Sys& sys, int fd, V4l2FormatInfo* format) {
  for (std::uint32_t j = 0; j < 256; ++j) {
    v4l2_frmsizeenum fs{};
    fs.index = j;
    fs.pixel_format = format->pixel_format;
    if (sys.ioctl(fd, VIDIOC_ENUM_FRAMESIZES, &fs) < 0) break;
    V4l2FrameSize size;
    if (fs.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      size.width = static_cast<int>(fs.discrete.width);
      size.height = static_cast<int>(fs.discrete.height);
    } else {
      size.width = static_cast<int>(fs.stepwise.min_width);
      size.height = static_cast<int>(fs.stepwise.min_height);
      size.max_width = static_cast<int>(fs.stepwise.max_width);
      size.max_height = static_cast<int>(fs.stepwise.max_height);
      size.step_width = static_cast<int>(fs.stepwise.step_width);
      size.step_height = static_cast<int>(fs.stepwise.step_height);
    }
    enum_intervals(sys, fd, format->pixel_format, &size);
    format->sizes.push_back(size);
    if (fs.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
  }
}

}  // namespace

std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Sys& sys, const std::string& dev_dir) {
  std::vector<V4l2DeviceInfo> out;
  const auto links = sys.by_id_links(dev_dir);
  for (const std::string& node : sys.video_nodes(dev_dir)) {
    V4l2DeviceInfo info;
    info.path = node;
    for (const auto& l : links)
      if (l.second == node) info.by_id.push_back(l.first);
    const int fd = sys.open(node, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      info.error = std::string("cannot open: ") + std::strerror(errno);
      out.push_back(info);
      continue;
    }
    v4l2_capability cap{};
    if (sys.ioctl(fd, VIDIOC_QUERYCAP, &cap) < 0) {
      info.error = std::string("VIDIOC_QUERYCAP failed: ") + std::strerror(errno);
      sys.close(fd);
      out.push_back(info);
      continue;
    }
    info.card = reinterpret_cast<const char*>(cap.card);
    info.driver = reinterpret_cast<const char*>(cap.driver);
    info.bus = reinterpret_cast<const char*>(cap.bus_info);
    info.device_caps = (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
    info.video_capture = (info.device_caps & V4L2_CAP_VIDEO_CAPTURE) && (info.device_caps & V4L2_CAP_STREAMING);
    if (info.video_capture) {
      for (std::uint32_t i = 0; i < 64; ++i) {
        v4l2_fmtdesc d{};
        d.index = i;
        d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
        if (sys.ioctl(fd, VIDIOC_ENUM_FMT, &d) < 0) break;
        V4l2FormatInfo f;
        f.pixel_format = d.pixelformat;
        f.description = reinterpret_cast<const char*>(d.description);
        f.compressed = (d.flags & V4L2_FMT_FLAG_COMPRESSED) != 0;
        enum_sizes(sys, fd, &f);
        info.formats.push_back(f);
      }
    }
    sys.close(fd);
    out.push_back(info);
  }
  return out;
}

std::string format_device_list(const std::vector<V4l2DeviceInfo>& devices, const std::string& dev_dir) {
  std::ostringstream os;
  if (devices.empty()) {
    os << "No V4L2 video devices found (no " << dev_dir << "/video* nodes). Plug in a UVC camera, check that the\n"
       << "uvcvideo driver is loaded (a kernel without V4L2, like a CI VM, has none), or replay a recording instead.\n";
    return os.str();
  }
  int capture_nodes = 0;
  for (const V4l2DeviceInfo& d : devices) {
    os << d.path;
    for (const auto& l : d.by_id) os << "  (" << l << ")";
    os << "\n";
    if (!d.error.empty()) {
      os << "  " << d.error << "\n\n";
      continue;
    }
    char caps[16];
    std::snprintf(caps, sizeof caps, "0x%08x", d.device_caps);
    os << "  card: " << d.card << "   driver: " << d.driver << "   bus: " << d.bus << "   device_caps: " << caps << "\n";
    if (!d.video_capture) {
      os << "  not a video capture node (metadata or output node): skipped\n\n";
      continue;
    }
    ++capture_nodes;
    if (d.formats.empty()) os << "  no formats listed yet (a v4l2loopback device lists them once a producer writes)\n";
    for (std::size_t i = 0; i < d.formats.size(); ++i) {
      const V4l2FormatInfo& f = d.formats[i];
      os << "  [" << i << "]: '" << fourcc_to_string(f.pixel_format) << "' (" << f.description
         << (f.compressed ? ", compressed" : "") << ")\n";
      for (const V4l2FrameSize& s : f.sizes) {
        if (s.max_width > 0) {
          os << "      Size: Stepwise " << s.width << "x" << s.height << " - " << s.max_width << "x" << s.max_height
             << " with step " << s.step_width << "/" << s.step_height << "\n";
        } else {
          os << "      Size: Discrete " << s.width << "x" << s.height << "\n";
        }
        for (double fps : s.fps) {
          char buf[64];
          std::snprintf(buf, sizeof buf, "          Interval: %.3fs (%.3f fps)\n", 1.0 / fps, fps);
          os << buf;
        }
      }
    }
    os << "\n";
  }
  if (capture_nodes == 0) os << "None of these nodes can capture video.\n";
  return os.str();
}

}  // namespace odgs
