// Soak of a real ivie-server process (issue 9): for N minutes, clients repeat the cycle "create a
// session -> 20 frames with changing views and Gaussian-sigma edits -> delete" while the server's
// resident memory (/proc/PID/statm, every second), each budgeted part of /metrics and the frame
// rate are sampled (a row every 10 s), then for a minute after the sessions end. Writes the table
// to --out; with --check, exits 1 when resident memory after the first 30 s grows beyond
// --max-growth (1.5, issue 9's bound) times its level at 30 s, exceeds --memory-budget + 300 MB at any time (issue 9's bounds), or a minute
// after the last session ended is more than --max-gap MB (150, issue 23's target) above the
// server's accounted parts.
// Depends on: cpp-httplib, nlohmann-json, the ivie-server binary (IVIE_SERVER_EXE), POSIX.
#include <fcntl.h>
#include <httplib.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

using nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {

struct Flags {
  double seconds = 180;
  int clients = 2;
  int size = 512;
  std::string volume = "embryo.nrrd";
  std::string budget = "1G";
  std::string out;  // empty: stdout only
  bool check = false;
  // How far resident memory may stay above the server's accounted parts once every session has
  // ended: issue 23's target, 150 MB.
  double max_gap = 150.0 * 1048576;
  // How far resident memory after the first 30 s may rise above its level at 30 s.
  double max_growth = 1.5;
  double interval = 10;  // seconds between rows
};

const char* kUsage =
    "bench_soak [--minutes M | --seconds S] [--clients N] [--size PX] [--volume NAME]\n"
    "           [--memory-budget BYTES(K|M|G)] [--out FILE] [--check] [--max-gap MB]\n"
    "           [--max-growth X]\n";

Flags parse(int argc, char** argv) {
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n%s", a.c_str(), kUsage);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--minutes") {
      f.seconds = 60 * std::stod(value());
    } else if (a == "--seconds") {
      f.seconds = std::stod(value());
    } else if (a == "--clients") {
      f.clients = std::stoi(value());
    } else if (a == "--size") {
      f.size = std::stoi(value());
    } else if (a == "--volume") {
      f.volume = value();
    } else if (a == "--memory-budget") {
      f.budget = value();
    } else if (a == "--out") {
      f.out = value();
    } else if (a == "--check") {
      f.check = true;
    } else if (a == "--max-gap") {
      f.max_gap = std::stod(value()) * 1048576;
    } else if (a == "--max-growth") {
      f.max_growth = std::stod(value());
    } else {
      std::fprintf(stderr, "unknown flag %s\n%s", a.c_str(), kUsage);
      std::exit(2);
    }
  }
  return f;
}

double bytes_of(const std::string& s) {
  const double x = std::stod(s);
  switch (s.empty() ? ' ' : s.back()) {
    case 'K':
      return x * 1024;
    case 'M':
      return x * 1024 * 1024;
    case 'G':
      return x * 1024 * 1024 * 1024;
    default:
      return x;
  }
}

// The width of a part's column in the table.
int column(const std::string& part) {
  return static_cast<int>(std::max<std::size_t>(9, part.size() + 3));
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The server as a child process: its stderr goes to a log file, where its port is read.
class ServerProcess {
 public:
  ServerProcess(const Flags& f, const fs::path& log) {
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 2);
      execl(IVIE_SERVER_EXE, IVIE_SERVER_EXE, "--host", "127.0.0.1", "--port", "0", "--data-root",
            IVIE_SHARED_DATA, "--memory-budget", f.budget.c_str(), "--quiet",
            static_cast<char*>(nullptr));
      _exit(127);
    }
    for (int i = 0; i < 600 && port_ == 0; ++i) {  // up to 60 s: a loaded machine starts slowly
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      std::ifstream in(log);
      std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      const auto at = text.find("listening on http://127.0.0.1:");
      if (at != std::string::npos) port_ = std::atoi(text.c_str() + at + 30);
      if (waitpid(pid_, nullptr, WNOHANG) == pid_) break;
    }
    if (port_ == 0) throw std::runtime_error("ivie-server did not start; see " + log.string());
  }
  ~ServerProcess() {
    if (alive()) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }
  int port() const { return port_; }
  // Whether the server is still running (a crash is the first thing a soak must catch).
  bool alive() {
    if (exited_) return false;
    exited_ = waitpid(pid_, nullptr, WNOHANG) == pid_;
    return !exited_;
  }
  // Resident bytes of the server process.
  double resident() const {
    std::ifstream statm("/proc/" + std::to_string(pid_) + "/statm");
    double pages = 0, resident = 0;
    statm >> pages >> resident;
    return resident * static_cast<double>(sysconf(_SC_PAGESIZE));
  }

 private:
  pid_t pid_ = -1;
  int port_ = 0;
  bool exited_ = false;
};

// The budgeted parts on /metrics: ivie_memory_bytes{part="..."} (and the older per-part gauges
// where a server has no such family).
std::map<std::string, double> memory_parts(const std::string& metrics) {
  std::map<std::string, double> parts;
  std::istringstream in(metrics);
  std::string line;
  const std::string family = "ivie_memory_bytes{part=\"";
  while (std::getline(in, line)) {
    if (line.rfind(family, 0) == 0) {
      const auto end = line.find('"', family.size());
      parts[line.substr(family.size(), end - family.size())] =
          std::stod(line.substr(line.find(' ', end) + 1));
    }
  }
  if (parts.empty()) {
    for (const auto& [name, part] : std::vector<std::pair<std::string, std::string>>{
             {"ivie_volume_bytes ", "volumes"}, {"ivie_frame_cache_bytes ", "frames"}}) {
      const auto at = metrics.find("\n" + name);
      if (at != std::string::npos) parts[part] = std::stod(metrics.substr(at + 1 + name.size()));
    }
  }
  return parts;
}

struct Totals {
  std::atomic<long> frames{0}, cycles{0}, errors{0};
  std::mutex m;
  std::string first_error;
  void error(const std::string& what) {
    ++errors;
    const std::lock_guard lock(m);
    if (first_error.empty()) first_error = what;
  }
};

// One client: the cycle until `stop`.
void client(int port, const Flags& f, int who, const std::atomic<bool>& stop, Totals& t) {
  httplib::Client c("127.0.0.1", port);
  c.set_keep_alive(true);
  c.set_read_timeout(120, 0);
  const json colormap = {{20, 0, 0, 0, 0}, {80, 0.9, 0.6, 0.4, 0.05}, {197, 1, 1, 1, 0.5}};
  for (long cycle = 0; !stop; ++cycle) {
    // A sigma sequence that keeps producing new chain outputs (and repeats, so caches hit too).
    auto sigma = [&](int edit) {
      return 0.5 + 0.25 * static_cast<double>((cycle * 3 + edit + who) % 9);
    };
    const json scene = {
        {"volume", {{"path", f.volume}}},
        {"transfer",
         {{"chain", {{{"op", "gaussian"}, {"sigma", {sigma(0), sigma(0), sigma(0)}}}}},
          {"colormap", colormap}}},
        {"image", {{"width", f.size}, {"height", f.size}, {"quality", 85}}}};
    auto r = c.Post("/api/v1/sessions", scene.dump(), "application/json");
    if (!r || r->status != 201) {
      t.error("create: " + (r ? std::to_string(r->status) + " " + r->body : "no answer"));
      std::this_thread::sleep_for(std::chrono::seconds(1));
      continue;
    }
    const std::string sess = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
    for (int i = 0; i < 20 && !stop; ++i) {
      json patch = {{"camera",
                     {{"azimuth_deg", 37 * cycle + 11 * i + 90 * who},
                      {"elevation_deg", -30 + (i * 7) % 60}}}};
      if (i % 5 == 4)  // a Gaussian-sigma edit every fifth frame
        patch["transfer"] = {
            {"chain", {{{"op", "gaussian"}, {"sigma", {sigma(i), sigma(i), sigma(i) / 2}}}}}};
      c.Patch(sess, patch.dump(), "application/json");
      // Mostly motion frames (a drag), a still frame after each sigma edit and at the end.
      const bool still = i % 5 == 4 || i == 19;
      auto fr = c.Get(sess + "/frame?motion=" + (still ? "0" : "1"));
      if (fr && fr->status == 200) {
        ++t.frames;
      } else {
        t.error("frame: " + (fr ? std::to_string(fr->status) + " " + fr->body : "no answer"));
      }
    }
    c.Delete(sess);
    ++t.cycles;
  }
}

// The 1-minute load average: the soak's frame rate means little without it on a shared machine.
std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string one;
  in >> one;
  return one.empty() ? "?" : one;
}

std::string utc_now() {
  char buf[64];
  const std::time_t now = std::time(nullptr);
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  const Flags f = parse(argc, argv);
  const fs::path log =
      fs::temp_directory_path() / ("bench_soak_server_" + std::to_string(getpid()) + ".log");
  ServerProcess server(f, log);
  const double budget = bytes_of(f.budget);

  std::ostringstream out;
  const auto emit = [&](const std::string& s) {
    std::fputs(s.c_str(), stdout);
    std::fflush(stdout);
    out << s;
  };
  char line[1024];
  std::snprintf(
      line, sizeof line,
      "# bench_soak %s: %.0f s, %d clients, %s, %dx%d JPEG, --memory-budget %s; "
      "ivie-server (slices2d, llvmpipe) as its own process\n"
      "# machine: %u cores, shared with other work (load average %s at the start)\n"
      "# cycle: create -> 20 frames (azimuth/elevation change every frame, Gaussian sigma "
      "edit every 5th, motion=1 except after an edit and the last) -> delete\n",
      utc_now().c_str(), f.seconds, f.clients, f.volume.c_str(), f.size, f.size, f.budget.c_str(),
      std::thread::hardware_concurrency(), load_average().c_str());
  emit(line);
  std::string command = "# command:";
  for (int i = 0; i < argc; ++i) command += std::string(" ") + argv[i];
  emit(command + "\n");

  httplib::Client probe("127.0.0.1", server.port());
  probe.set_read_timeout(30, 0);
  std::vector<std::string> part_names;
  {
    auto m = probe.Get("/metrics");
    if (m)
      for (const auto& [name, v] : memory_parts(m->body)) part_names.push_back(name);
  }
  std::string header = "#   t_s  rss_MB";
  for (const auto& p : part_names) {
    std::snprintf(line, sizeof line, " %*s", column(p), (p + "_MB").c_str());
    header += line;
  }
  header += " accounted_MB  gap_MB  frames/s  cycles  errors\n";
  emit(header);

  Totals totals;
  // One row of the table; answers the accounted bytes (the parts' sum).
  const auto row = [&](double t, double rss, double fps) {
    auto m = probe.Get("/metrics");
    const auto parts = m ? memory_parts(m->body) : std::map<std::string, double>{};
    std::snprintf(line, sizeof line, "%7.0f %7.1f", t, rss / 1048576);
    std::string text = line;
    double accounted = 0;
    for (const auto& p : part_names) {
      const auto it = parts.find(p);
      const double bytes = it == parts.end() ? 0.0 : it->second;
      accounted += bytes;
      std::snprintf(line, sizeof line, " %*.1f", column(p), bytes / 1048576);
      text += line;
    }
    std::snprintf(line, sizeof line, " %12.1f %7.1f %9.1f %7ld %7ld\n", accounted / 1048576,
                  (rss - accounted) / 1048576, fps, totals.cycles.load(), totals.errors.load());
    emit(text + line);
    return accounted;
  };
  const double rss_start = server.resident();
  row(0, rss_start, 0);

  std::atomic<bool> stop{false};
  const auto start = Clock::now();
  std::vector<std::thread> users;
  for (int u = 0; u < f.clients; ++u)
    users.emplace_back([&, u] { client(server.port(), f, u, stop, totals); });

  double rss_at_30 = 0, peak_after_30 = 0, peak = 0;
  long frames_before = 0;
  double last_row = 0;
  std::vector<double> fps_rows;
  while (seconds_since(start) < f.seconds) {
    std::this_thread::sleep_for(std::chrono::seconds(1));
    const double t = seconds_since(start), rss = server.resident();
    peak = std::max(peak, rss);
    if (t >= 30) {
      if (rss_at_30 == 0) rss_at_30 = rss;
      peak_after_30 = std::max(peak_after_30, rss);
    }
    if (t - last_row >= f.interval - 0.5) {
      const long frames = totals.frames;
      const double fps = static_cast<double>(frames - frames_before) / (t - last_row);
      fps_rows.push_back(fps);
      frames_before = frames;
      last_row = t;
      row(t, rss, fps);
    }
  }
  stop = true;
  for (auto& u : users) u.join();
  // The sessions have ended: within a minute resident memory must come back to what the server
  // accounts for (issue 23: within 150 MB). A row every 10 s shows how fast it does.
  emit("# all sessions ended\n");
  const auto ended = Clock::now();
  double rss_after = 0, accounted_after = 0, back_after = -1;
  while (seconds_since(ended) < 60) {
    std::this_thread::sleep_for(std::chrono::seconds(10));
    rss_after = server.resident();
    accounted_after = row(seconds_since(start), rss_after, 0);
    if (back_after < 0 && rss_after - accounted_after <= f.max_gap)
      back_after = seconds_since(ended);
  }
  const bool alive = server.alive();

  std::sort(fps_rows.begin(), fps_rows.end());
  const double fps_median = fps_rows.empty() ? 0 : fps_rows[fps_rows.size() / 2];
  const bool growth_ok = rss_at_30 == 0 || peak_after_30 <= f.max_growth * rss_at_30;
  const bool budget_ok = peak <= budget + 300.0 * 1048576;
  const bool back_ok = rss_after - accounted_after <= f.max_gap;
  std::snprintf(line, sizeof line,
                "# resident at 30 s %.1f MB, peak after 30 s %.1f MB (%.2fx; bound %.2gx: %s), peak "
                "%.1f MB (bound budget + 300 MB = %.0f MB: %s)\n"
                "# resident at the start %.1f MB; 60 s after the last session ended %.1f MB, "
                "accounted %.1f MB (gap %.1f MB; bound %.0f MB: %s; within it after %.0f s)\n"
                "# frames %ld (median %.1f frames/s), cycles %ld, errors %ld\n",
                rss_at_30 / 1048576, peak_after_30 / 1048576,
                rss_at_30 > 0 ? peak_after_30 / rss_at_30 : 0.0, f.max_growth,
                growth_ok ? "holds" : "BROKEN",
                peak / 1048576, (budget + 300.0 * 1048576) / 1048576,
                budget_ok ? "holds" : "BROKEN", rss_start / 1048576, rss_after / 1048576,
                accounted_after / 1048576, (rss_after - accounted_after) / 1048576,
                f.max_gap / 1048576, back_ok ? "holds" : "BROKEN", back_after, totals.frames.load(),
                fps_median, totals.cycles.load(), totals.errors.load());
  emit(line);
  emit("# load average at the end " + load_average() + "\n");
  if (!alive) emit("# THE SERVER DIED during the soak\n");
  if (!totals.first_error.empty())
    emit("# first error: " + totals.first_error.substr(0, 300) + "\n");
  if (!f.out.empty()) std::ofstream(f.out) << out.str();
  fs::remove(log);
  // A frame that fails is a bug unless it is rare (a 503 of --max-frame-ms on a machine busy
  // with other work): more than 1% fails the check.
  const bool errors_ok = totals.errors * 100 <= totals.frames;
  if (f.check &&
      (!alive || !growth_ok || !budget_ok || !back_ok || !errors_ok || totals.frames == 0))
    return 1;
  return 0;
}
