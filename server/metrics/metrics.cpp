// The server's metrics on prometheus-cpp (its registry, families and text serializer, which
// escape label values as the exposition format requires). Depends on: prometheus-cpp-core.
#include "server/metrics/metrics.h"

#include <prometheus/counter.h>
#include <prometheus/gauge.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>
#include <prometheus/text_serializer.h>

#include <cassert>
#include <variant>

namespace ivie::prometheus {

namespace pc = ::prometheus;

struct Registry::Impl {
  pc::Registry registry;
  struct Histo {
    pc::Family<pc::Histogram>* family;
    pc::Histogram::BucketBoundaries bounds;
  };
  using Family = std::variant<pc::Family<pc::Counter>*, pc::Family<pc::Gauge>*, Histo>;
  std::map<std::string, Family> families;
};

namespace {
pc::Labels to_map(const Labels& labels) { return {labels.begin(), labels.end()}; }

// The family of a declared metric.
Registry::Impl::Family& family_of(Registry::Impl& impl, const std::string& name) {
  const auto it = impl.families.find(name);
  assert(it != impl.families.end() && "prometheus::Registry: metric used before declared");
  return it->second;
}
}  // namespace

Registry::Registry() : impl_(std::make_unique<Impl>()) {}
Registry::~Registry() = default;

void Registry::counter(const std::string& name, const std::string& help) {
  const std::lock_guard lock(mutex_);
  impl_->families[name] = &pc::BuildCounter().Name(name).Help(help).Register(impl_->registry);
}

void Registry::gauge(const std::string& name, const std::string& help) {
  const std::lock_guard lock(mutex_);
  impl_->families[name] = &pc::BuildGauge().Name(name).Help(help).Register(impl_->registry);
}

void Registry::histogram(const std::string& name, const std::string& help,
                         std::vector<double> bounds) {
  const std::lock_guard lock(mutex_);
  impl_->families[name] = Impl::Histo{
      &pc::BuildHistogram().Name(name).Help(help).Register(impl_->registry), std::move(bounds)};
}

void Registry::add(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  auto& f = family_of(*impl_, name);
  if (auto* c = std::get_if<pc::Family<pc::Counter>*>(&f))
    (*c)->Add(to_map(labels)).Increment(v);
  else if (auto* g = std::get_if<pc::Family<pc::Gauge>*>(&f))
    (*g)->Add(to_map(labels)).Increment(v);
  else
    assert(false && "prometheus::Registry::add(): not a counter or gauge");
}

void Registry::set(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  auto& f = family_of(*impl_, name);
  if (auto* c = std::get_if<pc::Family<pc::Counter>*>(&f)) {
    // A counter mirrored from elsewhere only moves up.
    pc::Counter& counter = (*c)->Add(to_map(labels));
    if (v > counter.Value()) counter.Increment(v - counter.Value());
  } else if (auto* g = std::get_if<pc::Family<pc::Gauge>*>(&f)) {
    (*g)->Add(to_map(labels)).Set(v);
  } else {
    assert(false && "prometheus::Registry::set(): not a counter or gauge");
  }
}

void Registry::observe(const std::string& name, const Labels& labels, double v) {
  const std::lock_guard lock(mutex_);
  auto* h = std::get_if<Impl::Histo>(&family_of(*impl_, name));
  assert(h && "prometheus::Registry::observe(): not a histogram");
  if (h) h->family->Add(to_map(labels), h->bounds).Observe(v);
}

double Registry::value(const std::string& name, const Labels& labels) const {
  const std::lock_guard lock(mutex_);
  auto& f = family_of(*impl_, name);
  if (auto* c = std::get_if<pc::Family<pc::Counter>*>(&f)) return (*c)->Add(to_map(labels)).Value();
  if (auto* g = std::get_if<pc::Family<pc::Gauge>*>(&f)) return (*g)->Add(to_map(labels)).Value();
  return 0;
}

std::string Registry::text() const {
  const std::lock_guard lock(mutex_);
  return pc::TextSerializer().Serialize(impl_->registry.Collect());
}

}  // namespace ivie::prometheus
