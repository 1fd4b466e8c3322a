#include "app/progress.h"

namespace inkpass::app {

void print_progress(std::ostream& out, int finished, int total) {
  const int percent = total > 0 ? int(100LL * finished / total) : 100;
  out << "Progress: " << percent << "% (" << finished << "/" << total << " frames)\n"
      << "ALF_PROGRESS " << percent << "%\n"
      << "openjd_progress: " << percent << "\n"
      << std::flush;
}

}  // namespace inkpass::app
