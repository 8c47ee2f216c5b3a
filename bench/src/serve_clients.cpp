// odgs bench, serve section, second part: the mapping node in real time (`odgs map --realtime
// --serve PORT`) while N clients of its render service ask for 320x240 pinhole depth views
// as fast as they are answered. Measures what the service costs the robot (the node's own
// tracking latency, queue drops and held-out PSNR, from its report.json; compare the map
// section's real-time run, 0 clients) and what the clients get (answers, errors, latency).
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>

#include "child_process.h"
#include "json.h"
#include "runner.h"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <httplib.h>

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

// A loopback port that was free a moment ago (bound to 0 and released).
int free_loopback_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw std::runtime_error("socket() failed while looking for a free port");
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
                  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  ::close(fd);
  if (!ok) throw std::runtime_error("could not bind a loopback port");
  return ntohs(a.sin_port);
}

struct ClientTally {
  std::mutex m;
  long long answered = 0, not_ready = 0, errors = 0;
  std::vector<double> ms;
  std::string first_error;
};

// One client: POST /render until `done`, a fresh connection after any failure (the service
// is not up yet, or the node has ended).
void client_loop(int port, const std::atomic<bool>& done, ClientTally& t) {
  const std::string body =
      R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]}, "camera": {"model": "pinhole", "fx": 160, "fy": 160,)"
      R"( "cx": 160, "cy": 120, "width": 320, "height": 240}, "output": "depth16"})";
  while (!done.load()) {
    httplib::Client c("127.0.0.1", port);
    c.set_keep_alive(true);
    c.set_tcp_nodelay(true);
    c.set_connection_timeout(1, 0);
    c.set_read_timeout(30, 0);
    while (!done.load()) {
      const double t0 = wall_now_s();
      auto res = c.Post("/render", body, "application/json");
      const double ms = (wall_now_s() - t0) * 1e3;
      std::lock_guard<std::mutex> lock(t.m);
      if (!res) break;  // not listening (yet / any more): reconnect
      if (res->status == 200) {
        ++t.answered;
        t.ms.push_back(ms);
      } else if (res->status == 503) {
        ++t.not_ready;  // no map published yet
      } else {
        ++t.errors;
        if (t.first_error.empty()) t.first_error = std::to_string(res->status) + ": " + res->body;
      }
      if (res->status != 200) break;
    }
    if (!done.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

Json served_node_once(Runner& runner, const std::string& log, int clients) {
  const BenchOptions& o = runner.options();
  const std::string name = log_name(log);
  Json row;
  row["log"] = name;
  row["kind"] = "node_with_clients";
  row["clients"] = clients;
  const fs::path dir = runner.run_dir("serve", name, "realtime_clients" + std::to_string(clients));
  const std::string label = "serve " + name + ": odgs map --realtime with " + std::to_string(clients) + " client(s)";
  try {
    const int port = free_loopback_port();
    std::vector<std::string> args = {"map", "--log", log, "--out", dir.string(), "--quiet", "--no-images",
                                     "--realtime", "--serve", std::to_string(port)};
    if (o.quick) args.insert(args.end(), {"--max-frames", "30", "--refine-iterations", "60"});
    const std::vector<std::string> argv = runner.odgs_argv(args, true);
    const std::string log_path = runner.begin_run(label, argv, dir);
    const double t0 = wall_now_s();
    const int pid = start_child(argv, log_path);
    std::atomic<bool> done{false};
    ClientTally tally;
    std::vector<std::thread> threads;
    for (int k = 0; k < clients; ++k) threads.emplace_back(client_loop, port, std::cref(done), std::ref(tally));
    ChildResult r;
    while (!child_exited(pid, t0, &r)) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    done = true;
    for (std::thread& t : threads) t.join();
    row["requests_answered"] = tally.answered;
    row["answers_503_before_first_map"] = tally.not_ready;
    row["request_errors"] = tally.errors;
    if (!tally.first_error.empty()) row["first_request_error"] = tally.first_error;
    row["request_ms_median"] = runtime::number_or_null(median_of(tally.ms));
    row["renders_per_s"] = runtime::number_or_null(tally.answered / std::max(1e-9, r.wall_s));
    if (!runner.end_run(label, r.exit_code, r.wall_s, dir, row)) return row;
    const Json rep = read_json_file((dir / "report.json").string());
    copy_numbers(rep,
                 NumberFields{{"tracking_ms_median", "stages.tracking.median_ms"},
                  {"tracking_ms_p90", "stages.tracking.p90_ms"},
                  {"mapper_queue_drops", "drops.mapper_queue_drops"},
                  {"source_mailbox_overwrites", "drops.source_mailbox_overwrites"},
                  {"frames_read", "frames.read"},
                  {"psnr", "held_out.psnr"},
                  {"ate_percent_of_path", "trajectory.ate_rmse_percent_of_path"},
                  {"mapper_iterations", "map.mapper_iterations"}},
                 row);
    if (tally.errors > 0) runner.fail(label, "request errors: " + tally.first_error, row);
  } catch (const std::exception& e) {
    runner.fail(label, e.what(), row);
  }
  return row;
}

}  // namespace

Json run_served_node_runs(Runner& runner) {
  Json rows = Json::array();
  for (const std::string& log : runner.options().logs)
    for (int clients : runner.options().serve_clients) {
      if (runner.stopped()) return rows;
      rows.push_back(served_node_once(runner, log, clients));
    }
  return rows;
}

}  // namespace odgs::bench
