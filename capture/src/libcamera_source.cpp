#include "odgs/capture/libcamera_source.h"

#include "odgs/capture/error.h"
#include "odgs/capture/raw_frame.h"
#include "odgs/capture/v4l2_source.h"

#ifdef ODGS_HAVE_LIBCAMERA
#include <sys/mman.h>
#include <unistd.h>

#include <libcamera/libcamera.h>

#include <atomic>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>

#include "odgs/capture/mailbox.h"
#endif

namespace odgs {

void LibcameraOptions::check() const {
  fourcc_from_string(pixel_format);
  if (width <= 0 || height <= 0) throw InputError("libcamera options", 0, "width and height must be > 0");
  if (buffers < 1 || buffers > 16) throw InputError("libcamera options", 0, "buffers must be in [1, 16]");
  if (decode_scale != 1 && decode_scale != 2 && decode_scale != 4 && decode_scale != 8)
    throw InputError("libcamera options", 0, "decode_scale must be 1, 2, 4 or 8");
}

#ifndef ODGS_HAVE_LIBCAMERA

bool libcamera_available() { return false; }
std::vector<std::string> list_libcamera_cameras() { return {}; }

struct LibcameraSource::Impl {};

LibcameraSource::LibcameraSource(LibcameraOptions) {
  throw InputError("libcamera", 0, "odgs was built without libcamera (install libcamera-dev and re-run cmake)");
}
LibcameraSource::~LibcameraSource() = default;
std::optional<Frame> LibcameraSource::next() { return std::nullopt; }
SourceStats LibcameraSource::stats() const { return {}; }
std::string LibcameraSource::describe() const { return "libcamera (not built)"; }
void LibcameraSource::stop() {}

#else

namespace {

// libcamera allows one CameraManager per process: share it.
std::shared_ptr<libcamera::CameraManager> camera_manager() {
  static std::mutex mutex;
  static std::weak_ptr<libcamera::CameraManager> shared;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto m = shared.lock()) return m;
  auto m = std::make_shared<libcamera::CameraManager>();
  if (const int r = m->start(); r < 0)
    throw InputError("libcamera", 0, std::string("CameraManager::start failed: ") + std::strerror(-r));
  shared = m;
  return m;
}

}  // namespace

bool libcamera_available() { return true; }

std::vector<std::string> list_libcamera_cameras() {
  std::vector<std::string> ids;
  for (const auto& c : camera_manager()->cameras()) ids.push_back(c->id());
  return ids;
}

struct LibcameraSource::Impl {
  LibcameraOptions options;
  std::shared_ptr<libcamera::CameraManager> manager;
  std::shared_ptr<libcamera::Camera> camera;
  std::unique_ptr<libcamera::CameraConfiguration> config;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator;
  std::vector<std::unique_ptr<libcamera::Request>> requests;
  std::map<int, std::pair<void*, std::size_t>> mappings;  // dmabuf fd -> mapping
  libcamera::Stream* stream = nullptr;
  std::uint32_t fourcc_code = 0;
  int width = 0, height = 0, stride = 0;
  bool acquired = false, started = false;
  KeepLatestMailbox<RawFrame> mailbox;
  mutable std::mutex mutex;
  SourceStats stats;
  bool have_seq = false;
  std::int64_t last_seq = 0, lost_pending = 0;
  bool pending_gap = false;
  std::atomic<bool> stopping{false};

  [[noreturn]] void fail(const std::string& m) const { throw InputError("libcamera " + options.camera_id, 0, m); }

  void open() {
    manager = camera_manager();
    const auto cams = manager->cameras();
    if (cams.empty())
      fail("no libcamera cameras found (Debian's 0.0.3 drives CSI sensors on Raspberry Pi 4/VC4, IPU3, RkISP1, UVC; "
           "UVC 360 cameras are simpler through V4L2: `odgs devices`)");
    camera = options.camera_id.empty() ? cams.front() : manager->get(options.camera_id);
    if (!camera) {
      std::string list;
      for (const auto& c : cams) list += (list.empty() ? "" : ", ") + c->id();
      fail("camera not found (available: " + list + ")");
    }
    options.camera_id = camera->id();
    if (camera->acquire() < 0) fail("camera is in use by another process");
    acquired = true;
    config = camera->generateConfiguration({libcamera::StreamRole::VideoRecording});
    if (!config || config->size() != 1) fail("cannot generate a VideoRecording configuration");
    libcamera::StreamConfiguration& sc = config->at(0);
    const std::uint32_t want = fourcc_from_string(options.pixel_format);
    sc.pixelFormat = libcamera::PixelFormat(want);
    sc.size = libcamera::Size(static_cast<unsigned>(options.width), static_cast<unsigned>(options.height));
    sc.bufferCount = static_cast<unsigned>(options.buffers);
    const auto status = config->validate();
    if (status == libcamera::CameraConfiguration::Invalid) fail("configuration " + sc.toString() + " is invalid");
    if (sc.pixelFormat.fourcc() != want)
      fail("camera cannot deliver " + options.pixel_format + " (it offered " + sc.pixelFormat.toString() + ")");
    if (status == libcamera::CameraConfiguration::Adjusted)
      std::fprintf(stderr, "[libcamera] %s: configuration adjusted to %s\n", options.camera_id.c_str(), sc.toString().c_str());
    if (camera->configure(config.get()) < 0) fail("configure(" + sc.toString() + ") failed");
    stream = sc.stream();
    fourcc_code = sc.pixelFormat.fourcc();
    width = static_cast<int>(sc.size.width);
    height = static_cast<int>(sc.size.height);
    stride = static_cast<int>(sc.stride);
    allocator = std::make_unique<libcamera::FrameBufferAllocator>(camera);
    if (allocator->allocate(stream) < 0) fail("cannot allocate frame buffers");
    for (const auto& buffer : allocator->buffers(stream)) {
      for (const auto& plane : buffer->planes()) {
        const int fd = plane.fd.get();
        if (mappings.count(fd)) continue;
        const off_t size = ::lseek(fd, 0, SEEK_END);
        void* p = ::mmap(nullptr, static_cast<std::size_t>(size), PROT_READ, MAP_SHARED, fd, 0);
        if (p == MAP_FAILED) fail("cannot mmap a frame buffer");
        mappings[fd] = {p, static_cast<std::size_t>(size)};
      }
      std::unique_ptr<libcamera::Request> r = camera->createRequest();
      if (!r || r->addBuffer(stream, buffer.get()) < 0) fail("cannot create a request");
      requests.push_back(std::move(r));
    }
    camera->requestCompleted.connect(this, &Impl::on_completed);
    camera->disconnected.connect(this, &Impl::on_disconnected);
    if (camera->start() < 0) fail("start() failed");
    started = true;
    for (auto& r : requests)
      if (camera->queueRequest(r.get()) < 0) fail("queueRequest failed");
  }

  // libcamera's thread: copy, requeue at once, hand off.
  void on_completed(libcamera::Request* request) {
    if (request->status() == libcamera::Request::RequestCancelled || stopping) return;
    const libcamera::FrameBuffer* buffer = request->buffers().begin()->second;
    const libcamera::FrameMetadata& md = buffer->metadata();
    RawFrame raw;
    bool ok = md.status == libcamera::FrameMetadata::FrameSuccess;
    if (ok) {
      const auto& planes = buffer->planes();
      for (std::size_t i = 0; i < planes.size(); ++i) {
        const auto it = mappings.find(planes[i].fd.get());
        const std::size_t used = md.planes()[i].bytesused;
        if (it == mappings.end() || planes[i].offset + used > it->second.second) {
          ok = false;
          break;
        }
        const auto* src = static_cast<const std::uint8_t*>(it->second.first) + planes[i].offset;
        raw.data.insert(raw.data.end(), src, src + used);
      }
    }
    request->reuse(libcamera::Request::ReuseBuffers);
    camera->queueRequest(request);
    std::lock_guard<std::mutex> lock(mutex);
    const auto seq = static_cast<std::int64_t>(md.sequence);
    if (have_seq && seq > last_seq + 1) {
      stats.driver_drops += seq - last_seq - 1;
      lost_pending += seq - last_seq - 1;
    }
    have_seq = true;
    last_seq = seq;
    if (ok && is_jpeg_fourcc(fourcc_code)) {
      // Keep the JPEG up to its EOI (padding or a stale tail may follow, as with V4L2).
      const std::size_t end = jpeg_end_of_image(raw.data.data(), raw.data.size());
      ok = end > 0;
      raw.data.resize(end);
    }
    if (!ok || raw.data.empty()) {
      ++stats.rejected;
      ++lost_pending;
      return;
    }
    raw.pixel_format = fourcc_code;
    raw.width = width;
    raw.height = height;
    raw.bytes_per_line = is_jpeg_fourcc(fourcc_code) ? 0 : stride;
    raw.timestamp = static_cast<double>(md.timestamp) * 1e-9;
    raw.timestamp_source = TimestampSource::kDriverMonotonic;
    raw.sequence = seq;
    raw.lost_before = lost_pending;
    lost_pending = 0;
    const double t = raw.timestamp;
    mailbox.put(std::move(raw), t);
  }

  void on_disconnected() {
    {
      std::lock_guard<std::mutex> lock(mutex);
      stats.end_reason = "camera disconnected";
    }
    mailbox.close();
  }

  void close() {
    stopping = true;
    if (started) camera->stop();
    started = false;
    if (camera) {
      camera->requestCompleted.disconnect(this, &Impl::on_completed);
      camera->disconnected.disconnect(this, &Impl::on_disconnected);
    }
    requests.clear();
    for (auto& m : mappings) ::munmap(m.second.first, m.second.second);
    mappings.clear();
    if (allocator && stream) allocator->free(stream);
    allocator.reset();
    if (acquired) camera->release();
    acquired = false;
    camera.reset();
    mailbox.close();
  }
};

LibcameraSource::LibcameraSource(LibcameraOptions options) : impl_(std::make_unique<Impl>()) {
  options.check();
  impl_->options = std::move(options);
  try {
    impl_->open();
  } catch (...) {
    impl_->close();
    throw;
  }
}

LibcameraSource::~LibcameraSource() { impl_->close(); }

std::optional<Frame> LibcameraSource::next() {
  for (;;) {
    bool overwritten = false;
    std::optional<RawFrame> raw = impl_->mailbox.take(-1.0, &overwritten);
    if (!raw) return std::nullopt;
    RawFrame decoded_input = std::move(*raw);
    if (decoded_input.pixel_format == fourcc('R', 'G', '2', '4')) {
      // libcamera RGB888 is B, G, R in memory: OpenCV's BGR.
      const int stride = decoded_input.bytes_per_line > 0 ? decoded_input.bytes_per_line : 3 * decoded_input.width;
      if (decoded_input.data.size() < static_cast<std::size_t>(stride) * decoded_input.height) continue;
      Frame f;
      f.image = cv::Mat(decoded_input.height, decoded_input.width, CV_8UC3, decoded_input.data.data(),
                        static_cast<std::size_t>(stride))
                    .clone();
      f.timestamp = decoded_input.timestamp;
      f.sequence = decoded_input.sequence;
      f.camera = impl_->options.camera;
      std::lock_guard<std::mutex> lock(impl_->mutex);
      f.gap_before = decoded_input.gap_before() || overwritten || impl_->pending_gap;
      impl_->pending_gap = false;
      ++impl_->stats.frames;
      if (f.gap_before) ++impl_->stats.gaps;
      return f;
    }
    cv::Mat img = decode_raw_frame(decoded_input, impl_->options.decode_scale);
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (img.empty()) {
      ++impl_->stats.corrupt;
      impl_->pending_gap = true;
      continue;
    }
    Frame f;
    f.image = std::move(img);
    f.timestamp = decoded_input.timestamp;
    f.sequence = decoded_input.sequence;
    f.camera = impl_->options.camera;
    if (!f.camera && f.image.cols == 2 * f.image.rows)
      f.camera = std::make_shared<Equirectangular>(f.image.cols, f.image.rows);
    f.gap_before = decoded_input.gap_before() || overwritten || impl_->pending_gap;
    impl_->pending_gap = false;
    ++impl_->stats.frames;
    if (f.gap_before) ++impl_->stats.gaps;
    return f;
  }
}

SourceStats LibcameraSource::stats() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  SourceStats s = impl_->stats;
  const MailboxStats m = impl_->mailbox.stats();
  s.mailbox_overwrites = m.overwrites;
  s.last_age_s = m.last_age_s;
  s.max_age_s = m.max_age_s;
  s.mean_age_s = m.mean_age_s();
  return s;
}

std::string LibcameraSource::describe() const {
  return "libcamera " + impl_->options.camera_id + " (" + fourcc_to_string(impl_->fourcc_code) + " " +
         std::to_string(impl_->width) + "x" + std::to_string(impl_->height) + ")";
}

void LibcameraSource::stop() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->stats.end_reason.empty()) impl_->stats.end_reason = "stopped";
  }
  impl_->mailbox.close();
}

#endif  // ODGS_HAVE_LIBCAMERA

}  // namespace odgs
