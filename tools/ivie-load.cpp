// ivie-load: many concurrent users of an ivie-server (or of a balancer in front of several),
// a table of what they saw on stdout and, with --json, the same as JSON. Depends on: tools/load,
// tools/cli.
#include <fstream>
#include <iostream>

#include "renderer/core/errors.h"
#include "tools/cli.h"
#include "tools/load/load.h"

int main(int argc, char** argv) {
  return ivie::cli::run("ivie-load", [&] {
    bool help = false;
    const ivie::load::Config config = ivie::load::parse_args({argv + 1, argv + argc}, &help);
    if (help) {
      std::cout << ivie::load::usage();
      return 0;
    }
    const ivie::load::Report report = ivie::load::run(config);
    std::cout << ivie::load::table(report) << std::flush;
    if (!config.json_out.empty()) {
      std::ofstream out(config.json_out);
      out << ivie::load::to_json(report).dump(2) << "\n";
      if (!out) throw ivie::file_error(config.json_out, "cannot be written");
    }
    return 0;
  });
}
