// The render pool: N threads, each owning a Workspace (its GL context and renderers), that run
// frame jobs fairly across sessions: round-robin over the sessions with pending work, one job
// of a session at a time, and a newer job of a session replaces its queued older one (latest
// wins: the older request then receives the newer job's frame). Depends on: server/frames.
#pragma once
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "renderer/core/render.h"
#include "server/frames/frames.h"

namespace ivie {
class ReferenceRenderer;  // renderer/reference: a workspace's, named only here
}

namespace ivie::pool {

// What render.method "auto" stands for at one moment: a method, a slice factor (times its
// full-quality slice count), and whether it is the calibrated choice (false: the provisional one,
// until the calibration is ready).
struct AutoChoice {
  std::string method;
  double slice_factor = 1.0;
  bool calibrated = false;
};

// What one render thread owns. Made on that thread (GL objects belong to the thread that owns
// the context) and used only there.
class Workspace {
 public:
  virtual ~Workspace() = default;
  // The renderer for a method name (protocol::known_methods()); throws UserError when this
  // workspace cannot run it (e.g. no GL context could be made).
  virtual Renderer& renderer(const std::string& method) = 0;
  // What renders here (GL renderer string, "CPU").
  virtual std::string device() const = 0;
  // The reference stills are checked against (renderer/target); null: this workspace has none,
  // and its stills are drawn as asked, unchecked (the tests' fake renderers).
  virtual const ReferenceRenderer* reference() { return nullptr; }
  // What render.method "auto" stands for here, for a motion or a still frame. Throws UserError
  // where unsupported.
  virtual AutoChoice resolve_auto(bool motion);
  // Bytes its renderers keep between frames (an estimate).
  virtual std::size_t resident_bytes() const { return 0; }
  // Brings what its renderers keep within the workspace's share of the memory budget (called
  // after each job).
  virtual void trim() {}
};
using WorkspaceFactory = std::function<std::unique_ptr<Workspace>()>;

using FramePtr = std::shared_ptr<const frames::Frame>;
// A job's answer: the frame and the version of the session's scene it shows (cached frames are
// shared between versions and sessions, so the version travels beside the frame).
struct Result {
  FramePtr frame;
  std::uint64_t version = 0;
};
using Work = std::function<Result(Workspace&)>;

struct PoolStats {
  std::uint64_t done = 0;          // jobs run
  std::uint64_t superseded = 0;    // jobs replaced by a newer one before they ran
  std::size_t queued = 0;          // sessions with a pending job
  std::size_t busy = 0;            // jobs running now
  std::size_t heavy = 0;           // heavy jobs running now
  std::size_t resident_bytes = 0;  // the workspaces' renderers' bytes after their last job
};

class RenderPool {
 public:
  // Starts `threads` threads; each calls `factory` once, on itself. Returns when all are ready.
  RenderPool(int threads, WorkspaceFactory factory);
  ~RenderPool();
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  // Queues `work` for `key` (a session id; a unique key for one-off jobs). If `key` already has
  // a job waiting (not running), that job's work is replaced and the same future is returned,
  // so both requests get the newer frame. A job's exception reaches its future. A heavy job
  // (one that may take seconds: a huge image, the CPU reference) runs only while another thread
  // stays free of heavy jobs, so small frames of other sessions never wait behind it (with one
  // thread there is nothing to keep free).
  std::shared_future<Result> submit(const std::string& key, Work work, bool heavy = false);
  // Stops taking jobs, lets running ones finish, fails waiting ones; joins the threads.
  void stop();

  std::string device() const { return device_; }
  int threads() const { return static_cast<int>(threads_.size()); }
  PoolStats stats() const;
  // The share of its frame time a new job of `key` can have while other keys wait their turns:
  // threads / the keys that would then have work (`key` included), at most 1. A motion frame
  // that takes that share of its budget keeps every session at its frame rate.
  double share(const std::string& key) const;

 private:
  struct Job {
    Work work;
    bool heavy = false;
    std::promise<Result> promise;
    std::shared_future<Result> future;
  };
  struct Lane {  // one key's jobs
    std::unique_ptr<Job> pending;
    bool running = false;
  };
  // The oldest turn in the ring whose job may start now (ring_.end(): none may).
  std::deque<std::string>::iterator next_job();
  void run(std::size_t index, WorkspaceFactory factory, std::promise<std::string> ready);

  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::map<std::string, Lane> lanes_;
  std::deque<std::string> ring_;  // keys with a pending job and none running, oldest turn first
  bool stopping_ = false;
  int thread_count_ = 0;
  int heavy_running_ = 0;
  PoolStats stats_;
  std::vector<std::size_t> resident_;  // per thread, updated after each job
  std::string device_;
  std::vector<std::thread> threads_;
};

}  // namespace ivie::pool
