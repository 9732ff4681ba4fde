// mpsfx study <case>: speed/accuracy studies that sweep solver choices and chart error against cost.
#include "app/cli_common.h"

namespace mpsfx::cli {

void add_study(CLI::App& app, int& exit_code) {
  CLI::App* study = app.add_subcommand("study", "speed/accuracy studies (CSV + chart with the Pareto front)");
  study->require_subcommand(1);
  add_study_dambreak(*study, exit_code);
  add_study_surface(*study, exit_code);
  add_study_bubble(*study, exit_code);
}

}  // namespace mpsfx::cli
