// Prometheus registry and text format. Depends on: nothing.
#include "server/metrics/metrics.h"

#include <cassert>
#include <cmath>
#include <sstream>

namespace ivie::prometheus {

namespace {
// {a="x",b="y"} with the text format's escapes.
std::string render_labels(const Labels& labels) {
  if (labels.empty()) return "";
  std::string out = "{";
  for (const auto& [k, v] : labels) {
    if (out.size() > 1) out += ',';
    out += k + "=\"";
    for (char c : v) {
      if (c == '\\' || c == '"') out += '\\';
      out += c == '\n' ? 'n' : c;
    }
    out += '"';
  }
  return out + "}";
}

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}
}  // namespace

void Registry::counter(const std::string& name, const std::string& help) {
  const std::lock_guard lock(mutex_);
  families_[name] = Family{"counter", help, {}, {}};
}

void Registry::gauge(const std::string& name, const std::string& help) {
  const std::lock_guard lock(mutex_);
  families_[name] = Family{"gauge", help, {}, {}};
}

void Registry::histogram(const std::string& name, const std::string& help,
                         std::vector<double> bounds) {
  const std::lock_guard lock(mutex_);
  families_[name] = Family{"histogram", help, std::move(bounds), {}};
}

Registry::Family& Registry::family(const std::string& name, const char* type) {
  auto it = families_.find(name);
  assert(it != families_.end() && it->second.type == type &&
         "metrics::family(): undeclared metric or wrong type");
  (void)type;
  return it->second;
}

void Registry::add(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  family(name, "counter").series[render_labels(labels)].value += v;
}

void Registry::set(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  auto it = families_.find(name);
  // A counter kept elsewhere (e.g. the frame cache's hits) is mirrored here at scrape time.
  assert(it != families_.end() && it->second.type != "histogram" &&
         "metrics::set(): undeclared or a histogram");
  it->second.series[render_labels(labels)].value = v;
}

void Registry::observe(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  Family& f = family(name, "histogram");
  Series& s = f.series[render_labels(labels)];
  s.buckets.resize(f.bounds.size(), 0);
  for (std::size_t i = 0; i < f.bounds.size(); ++i)
    if (v <= f.bounds[i]) s.buckets[i] += 1;
  s.sum += v;
  s.count += 1;
}

double Registry::value(const std::string& name, const Labels& labels) const {
  const std::lock_guard lock(mutex_);
  const auto f = families_.find(name);
  if (f == families_.end()) return 0;
  const auto s = f->second.series.find(render_labels(labels));
  return s == f->second.series.end() ? 0 : s->second.value;
}

std::string Registry::text() const {
  const std::lock_guard lock(mutex_);
  std::string out;
  for (const auto& [name, f] : families_) {
    out += "# HELP " + name + " " + f.help + "\n# TYPE " + name + " " + f.type + "\n";
    for (const auto& [labels, s] : f.series) {
      if (f.type != "histogram") {
        out += name + labels + " " + number(s.value) + "\n";
        continue;
      }
      // The label set is stored rendered; "le" goes inside the braces.
      const std::string inner = labels.empty() ? "" : labels.substr(1, labels.size() - 2) + ",";
      for (std::size_t i = 0; i < f.bounds.size(); ++i)
        out += name + "_bucket{" + inner + "le=\"" + number(f.bounds[i]) + "\"} " +
               number(s.buckets[i]) + "\n";
      out += name + "_bucket{" + inner + "le=\"+Inf\"} " + number(s.count) + "\n";
      out += name + "_sum" + labels + " " + number(s.sum) + "\n";
      out += name + "_count" + labels + " " + number(s.count) + "\n";
    }
  }
  return out;
}

}  // namespace ivie::prometheus
