// A small Prometheus registry: counters, gauges and histograms with label sets, written in the
// Prometheus text exposition format (version 0.0.4). Depends on: nothing.
#pragma once
#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace ivie::prometheus {

// Label pairs in order, e.g. {{"method", "slices2d"}, {"mode", "motion"}}.
using Labels = std::vector<std::pair<std::string, std::string>>;

class Registry {
 public:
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

 private:
  struct Series {
    double value = 0;             // counter / gauge
    std::vector<double> buckets;  // histogram: cumulative counts per bound
    double sum = 0, count = 0;
  };
  struct Family {
    std::string type, help;
    std::vector<double> bounds;
    std::map<std::string, Series> series;  // by rendered label set
  };
  Family& family(const std::string& name, const char* type);

  mutable std::mutex mutex_;
  std::map<std::string, Family> families_;
};

}  // namespace ivie::prometheus
