// ctx3d kernel (internal) — what the scheduler runs on: the thread pool, the chunked
// wire's bounded queue, per-node CPU accounting and the run's log with progress bars.
// None of it knows graphs, nodes' meaning or the cache.
#pragma once

#include <pthread.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ctx3d/stage.hpp"  // DataPtr, Cancelled

namespace ctx3d::detail {

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

inline std::string now_iso() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);  // not gmtime: items are stored from several threads at once
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---- logging and progress --------------------------------------------------------------
class Logger {
 public:
  Logger(std::ostream& out, bool tty) : out_(out), tty_(tty) {}
  void open_file(const std::string& path) { file_.open(path, std::ios::app); }
  void line(const std::string& s) {
    std::lock_guard<std::mutex> lk(m_);
    clear_bar();
    out_ << s << "\n";
    out_.flush();
    if (file_) file_ << s << "\n" << std::flush;
  }
  // Progress: a redrawn bar on a terminal, a plain line every 10 s otherwise.
  void progress(const std::string& node, const std::string& key, double frac) {
    std::lock_guard<std::mutex> lk(m_);
    auto now = Clock::now();
    if (tty_) {
      if (std::chrono::duration<double>(now - last_bar_).count() < 0.1 && frac < 1) return;
      last_bar_ = now;
      int width = 30, fill = static_cast<int>(frac * width + 0.5);
      std::ostringstream ss;
      ss << "\r\033[K" << node << (key.empty() ? "" : " [" + key + "]") << " |" << std::string(fill, '#')
         << std::string(width - fill, ' ') << "| " << static_cast<int>(frac * 100) << "%";
      out_ << ss.str() << std::flush;
      bar_shown_ = true;
    } else {
      auto& last = last_line_[node];
      if (last.time_since_epoch().count() && std::chrono::duration<double>(now - last).count() < 10) return;
      last = now;
      std::ostringstream ss;
      ss << "ctx3d: " << node << (key.empty() ? "" : " [" + key + "]") << ": " << static_cast<int>(frac * 100) << "%";
      out_ << ss.str() << "\n" << std::flush;
    }
  }
  void finish() {
    std::lock_guard<std::mutex> lk(m_);
    clear_bar();
  }

 private:
  void clear_bar() {
    if (bar_shown_) out_ << "\r\033[K" << std::flush;
    bar_shown_ = false;
  }
  std::ostream& out_;
  bool tty_;
  std::ofstream file_;
  std::mutex m_;
  bool bar_shown_ = false;
  Clock::time_point last_bar_{};
  std::map<std::string, Clock::time_point> last_line_;
};

// ---- a small pool ------------------------------------------------------------------------
class Pool {
 public:
  explicit Pool(int n) {
    for (int k = 0; k < n; ++k) threads_.emplace_back([this] { work(); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lk(m_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }
  // Higher priority first; equal priorities in submission order. The scheduler gives a
  // node's tasks its depth in the graph, so work moves down a chain (features -> balance ->
  // train) before it widens, and a node's outputs are released early.
  void submit(std::function<void()> f, std::size_t priority = 0) {
    {
      std::lock_guard<std::mutex> lk(m_);
      q_.emplace(Key{priority, seq_++}, std::move(f));
      ++pending_;
    }
    cv_.notify_one();
  }
  std::size_t pending() {  // tasks queued or running
    std::lock_guard<std::mutex> lk(m_);
    return pending_;
  }
  void wait_idle() {
    std::unique_lock<std::mutex> lk(m_);
    idle_.wait(lk, [this] { return pending_ == 0; });
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> f;
      {
        std::unique_lock<std::mutex> lk(m_);
        cv_.wait(lk, [this] { return stop_ || !q_.empty(); });
        if (q_.empty()) return;
        auto it = q_.begin();
        f = std::move(it->second);
        q_.erase(it);
      }
      f();  // tasks catch their own exceptions
      {
        std::lock_guard<std::mutex> lk(m_);
        if (--pending_ == 0) idle_.notify_all();
      }
    }
  }
  struct Key {
    std::size_t priority, seq;
    bool operator<(const Key& o) const { return priority != o.priority ? priority > o.priority : seq < o.seq; }
  };
  std::vector<std::thread> threads_;
  std::map<Key, std::function<void()>> q_;
  std::size_t seq_ = 0;
  std::mutex m_;
  std::condition_variable cv_, idle_;
  std::size_t pending_ = 0;
  bool stop_ = false;
};

// ---- CPU time per node ---------------------------------------------------------------------
// A node's cpu_s is the CPU time spent for it, so cpu_s / wall_s (cores_used) shows a
// stage that leaves cores idle. Two parts:
//  - its pool threads: the CPU clock of the pool thread (pthread_getcpuclockid) while it
//    works on the node (prepare, cache restore or store, every item, assembly) - exact;
//  - every other thread's CPU (OpenMP workers, threads a stage starts): the process CPU
//    clock minus the pool, main and sampler threads' clocks, taken per interval between two
//    samples (every 20 ms and at each task's start and end) and charged to the tasks working
//    in that interval, in proportion to the extra threads the kernel allowed each of them
//    (ctx.threads() - 1; equally when none was allowed any).
// Limits: the second part is exact when at most one task with extra threads runs at a time
// (one scene per node, or --jobs 1). When two such tasks overlap their helpers' CPU is split
// by allowance, not by who used it (a task in a serial section gets a share of the other's
// OpenMP workers); the sum over nodes still equals the process's CPU. OpenMP workers that
// keep spinning after a parallel region (GOMP_SPINCOUNT) are charged to whichever task is
// working then, and a task shorter than the 20 ms sampling shares its interval's helper CPU
// with its neighbours. CPU no task was working for (the kernel between tasks) is in the
// run's total cpu_s only.
class CpuTracker {
 public:
  explicit CpuTracker(std::size_t nodes) : cpu_(nodes, 0.0) {
    kernel_.push_back({own_clock(), 0});
    kernel_.back().last = read(kernel_.back().clock);
    proc_last_ = proc_start_ = read(CLOCK_PROCESS_CPUTIME_ID);
  }
  // The calling (sampler) thread is the kernel's, not a stage's.
  void add_kernel_thread() {
    std::lock_guard<std::mutex> lk(m_);
    kernel_.push_back({own_clock(), 0});
    kernel_.back().last = read(kernel_.back().clock);
  }
  // A pool thread starts or stops working for a node (helpers: extra threads it may use).
  void enter(std::size_t node, int helpers) {
    std::lock_guard<std::mutex> lk(m_);
    sample_locked();
    auto& s = slot_locked();
    s.node = static_cast<long>(node);
    s.helpers = std::max(0, helpers);
  }
  void set_helpers(int helpers) {
    std::lock_guard<std::mutex> lk(m_);
    sample_locked();
    slot_locked().helpers = std::max(0, helpers);
  }
  void leave() {
    std::lock_guard<std::mutex> lk(m_);
    sample_locked();
    auto& s = slot_locked();
    s.node = -1;
    s.helpers = 0;
  }
  void sample() {
    std::lock_guard<std::mutex> lk(m_);
    sample_locked();
  }
  // After the pool is idle and before its threads exit (their clocks die with them).
  void freeze() {
    std::lock_guard<std::mutex> lk(m_);
    sample_locked();
    frozen_ = true;
  }
  double node_cpu(std::size_t k) const { return cpu_.at(k); }
  double total() const { return proc_last_ - proc_start_; }

  // Sets the node for the scope of one task function.
  struct Scope {
    CpuTracker& t;
    Scope(CpuTracker& tracker, std::size_t node, int helpers) : t(tracker) { t.enter(node, helpers); }
    ~Scope() { t.leave(); }
  };

 private:
  struct Clk {
    clockid_t clock;
    double last;
  };
  struct Slot {
    clockid_t clock;
    double last;
    long node = -1;
    int helpers = 0;
  };
  static clockid_t own_clock() {
    clockid_t c;
    return pthread_getcpuclockid(pthread_self(), &c) == 0 ? c : CLOCK_THREAD_CPUTIME_ID;
  }
  static double read(clockid_t c) {
    timespec ts{};
    if (clock_gettime(c, &ts) != 0) return -1;
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  Slot& slot_locked() {
    auto id = std::this_thread::get_id();
    auto it = slots_.find(id);
    if (it == slots_.end()) {
      Slot s;
      s.clock = own_clock();
      s.last = read(s.clock);
      it = slots_.emplace(id, s).first;
    }
    return it->second;
  }
  void sample_locked() {
    if (frozen_) return;
    double proc = read(CLOCK_PROCESS_CPUTIME_ID);
    double known = 0;
    for (auto& kc : kernel_) {
      double c = read(kc.clock);
      if (c < 0) continue;
      known += std::max(0.0, c - kc.last);
      kc.last = c;
    }
    double weight = 0;
    std::size_t busy = 0;
    for (auto& [id, s] : slots_) {
      double c = read(s.clock);
      if (c >= 0) {
        double d = std::max(0.0, c - s.last);
        s.last = c;
        known += d;
        if (s.node >= 0) cpu_[static_cast<std::size_t>(s.node)] += d;
      }
      if (s.node >= 0) weight += s.helpers, ++busy;
    }
    // Clocks are read one after another, so the difference can be a little negative.
    double others = std::max(0.0, (proc - proc_last_) - known);
    proc_last_ = proc;
    if (busy == 0 || others <= 0) return;
    for (auto& [id, s] : slots_)
      if (s.node >= 0)
        cpu_[static_cast<std::size_t>(s.node)] += weight > 0 ? others * s.helpers / weight : others / static_cast<double>(busy);
  }
  std::mutex m_;
  std::vector<double> cpu_;
  std::vector<Clk> kernel_;
  std::map<std::thread::id, Slot> slots_;
  double proc_start_ = 0, proc_last_ = 0;
  bool frozen_ = false;
};

// ---- per-node and per-task state -------------------------------------------------------------
// A chunked wire's queue for one scene (RunOptions::chunk_rows): the writer's item pushes,
// the reader's item (on a thread of its own, so a full queue cannot starve the pool) pops.
// Bounded, so the writer waits while the reader is behind; both give up when the run is
// cancelled. close(): the writer is done (ok: every chunk is in; digest set).
class Channel {
 public:
  Channel(std::size_t capacity, const std::atomic<bool>& cancel) : cap_(capacity), cancel_(cancel) {}
  void push(DataPtr v) {
    std::unique_lock<std::mutex> lk(m_);
    while (q_.size() >= cap_ && !reader_gone_) wait(lk);
    if (!reader_gone_) q_.push_back(std::move(v));
    ++pushed_;
    cv_.notify_all();
  }
  std::size_t pushed() {
    std::lock_guard<std::mutex> lk(m_);
    return pushed_;
  }
  DataPtr pop() {
    std::unique_lock<std::mutex> lk(m_);
    while (q_.empty() && !closed_) wait(lk);
    if (!q_.empty()) {
      auto v = std::move(q_.front());
      q_.pop_front();
      cv_.notify_all();
      return v;
    }
    if (!ok_) throw Cancelled();  // the writer failed (and has said why: Runner::fail)
    return nullptr;
  }
  void close(bool ok) {
    std::lock_guard<std::mutex> lk(m_);
    if (closed_) return;
    closed_ = true;
    ok_ = ok;
    cv_.notify_all();
  }
  // The reader has returned: later pushes are dropped. Returns once the writer has closed,
  // with whether it succeeded.
  bool reader_done() {
    std::unique_lock<std::mutex> lk(m_);
    abandon_locked();
    while (!closed_) wait(lk, false);
    return ok_;
  }
  // The reader threw: later pushes are dropped, and it does not wait.
  void abandon() {
    std::lock_guard<std::mutex> lk(m_);
    abandon_locked();
  }

 private:
  void abandon_locked() {
    reader_gone_ = true;
    q_.clear();
    cv_.notify_all();
  }
  void wait(std::unique_lock<std::mutex>& lk, bool cancellable = true) {
    cv_.wait_for(lk, std::chrono::milliseconds(50));
    if (cancellable && cancel_) throw Cancelled();
  }
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<DataPtr> q_;
  std::size_t cap_;
  const std::atomic<bool>& cancel_;
  bool closed_ = false, ok_ = false, reader_gone_ = false;
  std::size_t pushed_ = 0;
};

}  // namespace ctx3d::detail
