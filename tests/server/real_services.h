// The server's real parts for tests that render through an in-process App: the volume module's
// loaders, GL workspaces whose "auto" shares one calibration (the App reports it on /healthz and
// keys auto frames by it), and a 256 MiB chain evaluator.
// Depends on: server/http, server/methods, renderer/filters.
#pragma once
#include <cstddef>
#include <memory>

#include "renderer/filters/evaluator.h"
#include "server/http/app.h"
#include "server/methods/methods.h"

namespace ivie::test {

inline http::Services real_services() {
  auto calibration = std::make_shared<autoselect::BackgroundCalibration>(gl::Backend::automatic);
  return {
      store::default_source(), methods::workspace_factory(gl::Backend::automatic, 0, calibration),
      pipeline::evaluator_runner(std::make_shared<filters::ChainEvaluator>(std::size_t{256} << 20)),
      calibration};
}

}  // namespace ivie::test
