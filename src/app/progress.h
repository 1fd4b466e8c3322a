#pragma once
// Farm-parsable progress: after every frame that is finished (written, skipped as existing,
// or failed under --skip-bad-frames), one line for each scheduler's stock parser, so a run
// shows its progress with no wrapper and ends at 100% (docs/conventions.md):
//   Progress: 50% (2/4 frames)   Deadline's "Progress: (\d+)%" (and people)
//   ALF_PROGRESS 50%             Tractor / Alfred, at the start of a line
//   openjd_progress: 50          Open Job Description ("^openjd_progress: (.+)$", 0-100)

#include <ostream>

namespace inkpass::app {

void print_progress(std::ostream& out, int finished, int total);

}  // namespace inkpass::app
