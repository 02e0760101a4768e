// The server's Prometheus registry: counters, gauges and histograms with label sets, written in
// the text exposition format (version 0.0.4), by name so modules need not hold metric objects.
// Depends on: prometheus-cpp-core (in the .cpp).
#pragma once
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace ivie::prometheus {

// Label pairs in order, e.g. {{"method", "slices2d"}, {"mode", "motion"}}.
using Labels = std::vector<std::pair<std::string, std::string>>;

class Registry {
 public:
  Registry();
  ~Registry();
  Registry(const Registry&) = delete;
  Registry& operator=(const Registry&) = delete;

  // Declares a metric; every name is declared once before use.
  void counter(const std::string& name, const std::string& help);
  void gauge(const std::string& name, const std::string& help);
  void histogram(const std::string& name, const std::string& help, std::vector<double> bounds);

  // Adds to a counter, sets a gauge (or a counter mirrored from elsewhere), records a sample.
  void add(const std::string& name, const Labels& labels, double v = 1);
  void set(const std::string& name, const Labels& labels, double v);
  void observe(const std::string& name, const Labels& labels, double v);
  // A counter's or gauge's current value (0 when never touched).
  double value(const std::string& name, const Labels& labels) const;

  // Everything, in the text format.
  std::string text() const;

  struct Impl;  // prometheus-cpp's registry and the families by name (in the .cpp)

 private:
  mutable std::mutex mutex_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ivie::prometheus
