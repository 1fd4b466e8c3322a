// `inkpass diff A B`: OIIO idiff (2.4) with GNU long options. Its thresholds, report and
// exit codes are idiff's, so idiff's users and their CI checks read it the same way; the
// comparison itself is core/compare.

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <new>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "app/commands.h"
#include "core/compare.h"
#include "core/diagnostics.h"
#include "core/perceptual.h"
#include "core/text.h"
#include "io/atomic_file.h"
#include "io/image_io.h"

namespace inkpass::app {
namespace {

// idiff's exit codes, not ExitCode: the verdict is the result, not an error.
enum DiffExit : int {
  kExitPass = 0,
  kExitWarning = 1,
  kExitFailure = 2,
  // Different size, channel set or MIP levels, or --channels names an absent channel.
  kExitLayout = 3,
  kExitFile = 4,  // an input could not be read or the difference image not written
};

struct DiffOptions {
  std::string a;
  std::string b;
  CompareThresholds thresholds;
  std::string channels_arg;
  std::vector<std::string> channels;  // from channels_arg, each name once
  std::string out;
  bool out_only_if_different = false;
  bool absolute = false;
  float scale = 1;
  bool quiet = false;
  bool idiff_compat = false;
  bool perceptual = false;  // -p: Yee's perceptual test as well
  bool all_levels = false;  // -a: every subimage and MIP level
};

// CLI11's own ranges let NaN through (every comparison with it is false), and a NaN
// threshold would silently pass any pair of images.
std::string number(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string percent_of(int64_t count, int64_t total) {
  std::ostringstream out;
  out << std::setprecision(3) << (total > 0 ? 100.0 * double(count) / double(total) : 0.0);
  return out.str() + "%";
}

std::string count_and_percent(int64_t count, int64_t total) {
  return std::to_string(count) + " (" + percent_of(count, total) + ")";
}

std::vector<std::string> names_of(const io::ImageHeader& header) {
  std::vector<std::string> names;
  for (const auto& c : header.channels) names.push_back(c.name);
  return names;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
  return std::find(names.begin(), names.end(), name) != names.end();
}

std::vector<std::string> missing_from(const std::vector<std::string>& wanted,
                                      const std::vector<std::string>& names) {
  std::vector<std::string> missing;
  for (const auto& n : wanted)
    if (!contains(names, n)) missing.push_back(n);
  return missing;
}

// "R,,G," is R and G: a stray comma is a typo, never a channel with no name.
std::vector<std::string> split_channels(const std::string& list) {
  std::vector<std::string> names;
  std::istringstream in(list);
  for (std::string name; std::getline(in, name, ',');)
    if (!name.empty() && !contains(names, name)) names.push_back(name);
  if (!list.empty() && names.empty())
    fail_usage("diff-channels", "--channels '" + list + "' names no channel",
               "give a comma-separated list such as R,G,B");
  return names;
}

void print_error(const Diagnostic& d) {
  std::cerr << "inkpass: " << d.format() << "\n";
}

Diagnostic layout_error(std::string code, std::string message, std::string file = {},
                        std::string hint = {}) {
  return {Severity::error, std::move(code), std::move(message), {std::move(file)}, std::move(hint)};
}

// The channels to compare, or the reasons the two files cannot be compared (empty channels).
struct Layout {
  std::vector<std::string> channels;
  std::vector<Diagnostic> errors;
};

Layout check_layout(const DiffOptions& o, const io::ImageHeader& ha, const io::ImageHeader& hb) {
  Layout layout;
  if (ha.width != hb.width || ha.height != hb.height) {
    layout.errors.push_back(layout_error(
        "diff-size", "images differ in size: \"" + o.a + "\" is " + std::to_string(ha.width) + "x" +
                         std::to_string(ha.height) + ", \"" + o.b + "\" is " +
                         std::to_string(hb.width) + "x" + std::to_string(hb.height)));
  }
  const std::vector<std::string> names_a = names_of(ha), names_b = names_of(hb);
  if (o.channels.empty()) {
    const auto only_a = missing_from(names_a, names_b), only_b = missing_from(names_b, names_a);
    if (!only_a.empty() || !only_b.empty()) {
      std::string message = "images have different channels:";
      if (!only_a.empty()) message += " only in \"" + o.a + "\": " + join(only_a) + ";";
      if (!only_b.empty()) message += " only in \"" + o.b + "\": " + join(only_b) + ";";
      message.pop_back();
      std::vector<std::string> common;
      for (const auto& n : names_a)
        if (contains(names_b, n)) common.push_back(n);
      layout.errors.push_back(layout_error(
          "diff-channels", message, {},
          common.empty() ? "" : "compare the common ones with --channels " + join(common)));
    }
    layout.channels = names_a;
  } else {
    layout.channels = o.channels;
    for (const auto& [path, names] : {std::pair(o.a, names_a), std::pair(o.b, names_b)}) {
      for (const auto& n : missing_from(layout.channels, names)) {
        layout.errors.push_back(layout_error("diff-channel-missing",
                                             "no channel '" + n + "' to compare", path,
                                             "the file has " + join(names)));
      }
    }
  }
  if (!layout.errors.empty()) layout.channels.clear();
  return layout;
}

// Right-aligned columns except the first, so the numbers line up under their headings.
std::string format_table(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> widths(rows.front().size(), 0);
  for (const auto& row : rows)
    for (size_t i = 0; i < row.size(); ++i) widths[i] = std::max(widths[i], row[i].size());
  std::ostringstream out;
  for (const auto& row : rows) {
    for (size_t i = 0; i < row.size(); ++i) {
      out << "  " << (i == 0 ? std::left : std::right) << std::setw(int(widths[i])) << row[i];
    }
    out << "\n";
  }
  return out.str();
}

std::string location(int x, int y, const std::string& channel = {}) {
  return "(" + std::to_string(x) + ", " + std::to_string(y) +
         (channel.empty() ? "" : ", " + channel) + ")";
}

std::string report(const DiffOptions& o, const Image& a, const Image& b, const CompareResult& r) {
  const CompareThresholds& t = o.thresholds;
  std::vector<std::vector<std::string>> rows = {{"channel", "mean error", "RMS error", "max error",
                                                 "at", "over warn " + number(t.warn),
                                                 "over fail " + number(t.fail), "NaN/Inf"}};
  for (const ChannelStats& c : r.channels) {
    rows.push_back({c.name, number(c.mean_error), number(c.rms_error), number(c.max_error),
                    c.max_error > 0 ? location(c.max_x, c.max_y) : "-",
                    count_and_percent(c.warn_count, r.pixel_count),
                    count_and_percent(c.fail_count, r.pixel_count),
                    std::to_string(c.nonfinite_mismatches)});
  }
  std::ostringstream out;
  out << format_table(rows);
  out << "  Mean error = " << number(r.mean_error) << "\n";
  out << "  RMS error = " << number(r.rms_error) << "\n";
  out << "  Peak SNR = " << number(r.psnr) << "\n";
  out << "  Max error = " << number(r.max_error);
  if (r.max_error > 0) {
    const std::string& channel = r.channels[size_t(r.max_channel)].name;
    out << " @ " << location(r.max_x, r.max_y, channel) << "  values are "
        << number(a.plane(channel).at(r.max_x, r.max_y)) << " vs "
        << number(b.plane(channel).at(r.max_x, r.max_y));
  }
  out << "\n";
  out << "  " << r.warn_pixels << " pixels (" << percent_of(r.warn_pixels, r.pixel_count)
      << ") over " << number(t.warn) << "\n";
  out << "  " << r.fail_pixels << " pixels (" << percent_of(r.fail_pixels, r.pixel_count)
      << ") over " << number(t.fail) << "\n";
  out << "  " << r.nonfinite_mismatches << " NaN/Inf mismatches\n";
  return out.str();
}

// fmt's "{}" of a float, as idiff prints values and thresholds: the shortest text that
// reads back as the same float ("1e-06", "0.99607843").
std::string shortest(float v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;
  return std::string(text, end);
}

std::string printf_g(const char* format, double v) {
  if (std::isnan(v)) return "nan";  // fmt's spelling; printf's can be "-nan"
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

// Channel c's name as idiff prints it: image A's, else B's (channels match by index).
std::string idiff_channel_name(const io::StoredImage& a, const io::StoredImage& b, int c) {
  const auto& ca = a.pixels.channels();
  return c < int(ca.size()) ? ca[size_t(c)].name : b.pixels.channels()[size_t(c)].name;
}

// What `-o` writes: the difference over the union of the two windows, channels by index,
// as idiff's. False (after printing why) when the file cannot be written.
bool write_idiff_difference(const DiffOptions& o, const io::StoredImage& a,
                            const io::StoredImage& b) {
  const IdiffImage ia{&a.pixels, a.x, a.y}, ib{&b.pixels, b.x, b.y};
  const int x0 = std::min(a.x, b.x), y0 = std::min(a.y, b.y);
  const int x1 = std::max(a.x + a.pixels.width(), b.x + b.pixels.width());
  const int y1 = std::max(a.y + a.pixels.height(), b.y + b.pixels.height());
  const int channels = int(std::max(a.pixels.channels().size(), b.pixels.channels().size()));
  Image difference(x1 - x0, y1 - y0);
  for (int c = 0; c < channels; ++c) {
    Plane& p = difference.add_channel(idiff_channel_name(a, b, c));
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const float d = (idiff_value(ia, c, x, y) - idiff_value(ib, c, x, y)) * o.scale;
        p.at(x - x0, y - y0) = o.absolute ? std::fabs(d) : d;
      }
  }
  try {
    io::WriteOptions write;
    write.default_type = io::PixelType::float32;
    io::write_image(difference, o.out, write);
  } catch (const Failure& f) {
    print_error(f.diagnostic());
    return false;
  }
  return true;
}

// idiff's report of one compared level (idiff.cpp's main, 2.4.7).
void print_idiff_report(const DiffOptions& o, const io::StoredImage& a, const io::StoredImage& b,
                        const IdiffResult& r, int64_t perceptual_failures) {
  const IdiffImage ia{&a.pixels, a.x, a.y}, ib{&b.pixels, b.x, b.y};
  auto values_at = [](const IdiffImage& im, int x, int y) {
    std::string out;
    for (size_t c = 0; c < im.pixels->channels().size(); ++c)
      out += (out.empty() ? "" : ", ") + shortest(idiff_value(im, int(c), x, y));
    return out;
  };
  const CompareThresholds& t = o.thresholds;
  std::cout << "  Mean error = " << printf_g("%g", r.mean_error) << "\n"
            << "  RMS error = " << printf_g("%g", r.rms_error) << "\n"
            << "  Peak SNR = " << printf_g("%g", r.psnr) << "\n"
            << "  Max error  = " << printf_g("%g", r.max_error);
  if (r.max_error != 0)
    std::cout << " @ (" << r.max_x << ", " << r.max_y << ", "
              << idiff_channel_name(a, b, r.max_channel) << ")  values are "
              << values_at(ia, r.max_x, r.max_y) << " vs " << values_at(ib, r.max_x, r.max_y);
  std::cout << "\n";
  const double pixels = double(r.pixel_count);
  std::cout << "  " << r.warn_pixels << " pixels ("
            << printf_g("%1.3g", 100.0 * double(r.warn_pixels) / pixels) << "%) over "
            << shortest(float(t.warn)) << "\n"
            << "  " << r.fail_pixels << " pixels ("
            << printf_g("%1.3g", 100.0 * double(r.fail_pixels) / pixels) << "%) over "
            << shortest(float(t.fail)) << "\n";
  if (o.perceptual)
    std::cout << "  " << perceptual_failures << " pixels ("
              << printf_g("%3g", 100.0 * double(perceptual_failures) / pixels)
              << "%) failed the perceptual test\n";
}

// --idiff-compat: idiff 2.4.7's reading, comparison, report and verdict (core/compare.h's
// compare_like_idiff), over its subimages and MIP levels, for golden tests written against
// idiff's verdicts. The loop and its messages are idiff.cpp's main (docs/idiff-2.4.7.md §6).
int run_diff_idiff_compat(const DiffOptions& o) {
  if (!o.channels.empty())
    fail_usage("diff-idiff-compat",
               "--channels cannot be used with --idiff-compat: idiff compares every channel, by "
               "index",
               "drop --channels, or drop --idiff-compat to compare channels by name");
  if (!o.quiet) std::cout << "Comparing \"" << o.a << "\" and \"" << o.b << "\"\n";
  const char* reading = o.a.c_str();
  auto file_error = [&](const Diagnostic& d) {
    print_error(d);
    return kExitFile;
  };
  try {
    const io::IdiffReader file_a(o.a);
    reading = o.b.c_str();
    const io::IdiffReader file_b(o.b);
    int ret = kExitPass;
    bool wrote = true, difference_pending = !o.out.empty();
    for (int s = 0; s < file_a.subimages(); ++s) {
      if (s > 0 && !o.all_levels) break;
      if (s >= file_b.subimages()) break;
      const int levels = file_a.mip_levels(s);
      const bool levels_differ = levels != file_b.mip_levels(s);
      if (levels_differ && !o.quiet)
        std::cout << "Files do not match in their number of MIPmap levels\n";
      for (int m = 0; m < levels; ++m) {
        if (m > 0 && !o.all_levels) break;
        if (m > 0 && levels_differ) {
          std::cerr << "Files do not match in their number of MIPmap levels\n";
          ret = kExitLayout;
          break;
        }
        reading = o.a.c_str();
        const io::StoredImage a = file_a.read(s, m);
        reading = o.b.c_str();
        const io::StoredImage b = file_b.read(s, m);
        const IdiffImage ia{&a.pixels, a.x, a.y}, ib{&b.pixels, b.x, b.y};
        const int64_t perceptual = o.perceptual ? perceptual_failures_like_idiff(ia, ib) : 0;
        const IdiffResult r = compare_like_idiff(ia, ib, o.thresholds, perceptual);
        if (r.verdict == Verdict::failure)
          ret = kExitFailure;
        else if (r.verdict == Verdict::warning && ret != kExitFailure)
          ret = kExitWarning;
        if (ret != kExitPass && !o.quiet) {
          if (o.all_levels) {
            if (file_a.subimages() > 1) std::cout << "Subimage " << s << " ";
            if (levels > 1) std::cout << " MIP level " << m << " ";
            if (file_a.subimages() > 1 || levels > 1) std::cout << ": ";
            std::cout << a.pixels.width() << " x " << a.pixels.height() << ", "
                      << a.pixels.channels().size() << " channels\n";
          }
          print_idiff_report(o, a, b, r, perceptual);
        }
        // idiff writes the first level it compares, or with -od the first that differs.
        if (difference_pending && (r.max_error != 0 || !o.out_only_if_different)) {
          wrote = write_idiff_difference(o, a, b);
          difference_pending = false;
        }
      }
    }
    if (o.all_levels && file_a.subimages() != file_b.subimages()) {
      if (!o.quiet)
        std::cerr << "Images had differing numbers of subimages (" << file_a.subimages() << " vs "
                  << file_b.subimages() << ")\n";
      ret = kExitFailure;
    }
    if (!o.all_levels && (file_a.subimages() > 1 || file_b.subimages() > 1) && !o.quiet)
      std::cout << "Only compared the first subimage (of " << file_a.subimages() << " and "
                << file_b.subimages() << ", respectively)\n";
    // idiff -q says FAILURE on stderr, and nothing else.
    const char* verdict = ret == kExitPass ? "PASS" : ret == kExitWarning ? "WARNING" : "FAILURE";
    if (!o.quiet)
      std::cout << verdict << "\n";
    else if (ret != kExitPass && ret != kExitWarning)
      std::cerr << verdict << "\n";
    return wrote ? ret : kExitFile;
  } catch (const Failure& f) {
    return file_error(f.diagnostic());
  } catch (const std::bad_alloc&) {
    return file_error(
        {Severity::error, "out-of-memory", "not enough memory to read both images", {reading}, {}});
  }
}

// The channels -p reads as red, green and blue: R, G, B, else the first layer's X.R, X.G,
// X.B, else the first three compared (a missing one reads 0, as idiff's).
std::vector<std::string> perceptual_channels(const std::vector<std::string>& compared) {
  if (contains(compared, "R") && contains(compared, "G") && contains(compared, "B"))
    return {"R", "G", "B"};
  for (const auto& name : compared) {
    const auto dot = name.rfind('.');
    if (dot == std::string::npos || name.substr(dot + 1) != "R") continue;
    const std::string layer = name.substr(0, dot + 1);
    if (contains(compared, layer + "G") && contains(compared, layer + "B"))
      return {layer + "R", layer + "G", layer + "B"};
  }
  return {compared.begin(), compared.begin() + std::min<ptrdiff_t>(3, ssize(compared))};
}

// One compared level: the numeric result, Yee's count (-p), and the verdict of both.
struct LevelResult {
  CompareResult numbers;
  int64_t perceptual_failures = 0;
  Verdict verdict = Verdict::pass;
};

LevelResult compare_level(const DiffOptions& o, const Image& a, const Image& b,
                          const std::vector<std::string>& channels) {
  LevelResult level;
  level.numbers = compare_images(a, b, channels, o.thresholds);
  level.verdict = level.numbers.verdict;
  if (o.perceptual) {
    PerceptualInput input;
    input.width = a.width();
    input.height = a.height();
    const std::vector<std::string> rgb = perceptual_channels(channels);
    for (size_t c = 0; c < rgb.size(); ++c) {
      input.a[c] = &a.plane(rgb[c]);
      input.b[c] = &b.plane(rgb[c]);
    }
    level.perceptual_failures = perceptual_failures(input);
    // Pixels a viewer would see differ fail as numeric failures do: over failpercent and
    // over allowfailures.
    const CompareThresholds& t = o.thresholds;
    if (double(level.perceptual_failures) * 100.0 >
            t.fail_percent * double(level.numbers.pixel_count) &&
        level.perceptual_failures > t.allow_failures)
      level.verdict = Verdict::failure;
  }
  if (!o.quiet) {
    std::cout << report(o, a, b, level.numbers);
    if (o.perceptual)
      std::cout << "  " << level.perceptual_failures << " pixels ("
                << percent_of(level.perceptual_failures, level.numbers.pixel_count)
                << ") failed the perceptual test\n";
  }
  return level;
}

int run_diff(const DiffOptions& o) {
  if (!o.out.empty()) io::refuse_writing_over_inputs(o.out, {o.a, o.b});  // exit 2
  if (o.idiff_compat) return run_diff_idiff_compat(o);
  if (!o.quiet) std::cout << "Comparing \"" << o.a << "\" and \"" << o.b << "\"\n";

  // Headers first: a size or channel mismatch is reported without decoding any pixels, and
  // an absent --channels name gets exit 3 rather than the reader's error.
  io::ImageHeader ha, hb;
  try {
    ha = io::read_header(o.a);
    hb = io::read_header(o.b);
  } catch (const Failure& f) {
    print_error(f.diagnostic());
    return kExitFile;
  }
  const Layout layout = check_layout(o, ha, hb);
  if (!layout.errors.empty()) {
    for (const auto& d : layout.errors) print_error(d);
    return kExitLayout;
  }
  if (o.all_levels && ha.mip_levels != hb.mip_levels) {
    print_error(layout_error("diff-mip-levels", "images have different MIP levels: \"" + o.a +
                                                    "\" has " + std::to_string(ha.mip_levels) +
                                                    ", \"" + o.b + "\" has " +
                                                    std::to_string(hb.mip_levels)));
    return kExitLayout;
  }

  Verdict verdict = Verdict::pass;
  bool wrote = true, difference_pending = !o.out.empty();
  const int levels = o.all_levels ? ha.mip_levels : 1;
  for (int m = 0; m < levels; ++m) {
    Image a, b;
    const std::string* reading = &o.a;
    try {
      io::ReadOptions read;
      read.channels = o.channels;
      read.mip_level = m;
      a = io::read_image(o.a, read);
      reading = &o.b;
      b = io::read_image(o.b, read);
    } catch (const Failure& f) {
      print_error(f.diagnostic());
      return kExitFile;
    } catch (const std::bad_alloc&) {  // idiff's code for a file it cannot read, not WARNING
      print_error({Severity::error,
                   "out-of-memory",
                   "not enough memory to read both images",
                   {*reading},
                   {}});
      return kExitFile;
    }
    if (a.width() != b.width() || a.height() != b.height()) {
      print_error(layout_error(
          "diff-size", "MIP level " + std::to_string(m) + " differs in size between the images"));
      return kExitLayout;
    }
    if (levels > 1 && !o.quiet)
      std::cout << "MIP level " << m << ": " << a.width() << " x " << a.height() << "\n";
    const LevelResult level = compare_level(o, a, b, layout.channels);
    verdict = std::max(verdict, level.verdict);
    // -od: the first level whose images differ at all, as idiff decides it.
    if (difference_pending && (level.numbers.max_error != 0 || !o.out_only_if_different)) {
      difference_pending = false;
      try {
        io::WriteOptions write;
        write.default_type = io::PixelType::float32;
        io::write_image(
            difference_image(a, b, layout.channels, {.absolute = o.absolute, .scale = o.scale}),
            o.out, write);
      } catch (const Failure& f) {
        print_error(f.diagnostic());
        wrote = false;
      }
    }
  }
  if (!o.all_levels && (ha.mip_levels > 1 || hb.mip_levels > 1) && !o.quiet)
    std::cout << "Only compared MIP level 0 (of " << ha.mip_levels << " and " << hb.mip_levels
              << " levels); -a compares every level\n";

  std::cout << to_string(verdict) << "\n";
  if (!wrote) return kExitFile;
  switch (verdict) {
    case Verdict::pass:
      return kExitPass;
    case Verdict::warning:
      return kExitWarning;
    case Verdict::failure:
      return kExitFailure;
  }
  return kExitFailure;
}

}  // namespace

bool accept_idiff_spellings(std::vector<std::string>& args, std::string& unknown) {
  static const std::set<std::string, std::less<>> kIdiffOptions = {
      "fail",         "failrelative", "failpercent", "hardfail", "allowfailures", "warn",
      "warnrelative", "warnpercent",  "hardwarn",    "od",       "abs",           "scale"};
  unknown.clear();
  auto diff = std::find(args.begin(), args.end(), "diff");
  if (diff == args.end()) return false;
  for (auto it = std::next(diff); it != args.end(); ++it) {
    std::string& arg = *it;
    if (arg.size() < 3 || arg[0] != '-' || arg[1] == '-') continue;  // -o, -q, --x, files
    if (std::isdigit(static_cast<unsigned char>(arg[1])) || arg[1] == '.') continue;  // -0.5
    if (kIdiffOptions.count(std::string_view(arg).substr(1))) {
      arg.insert(0, "-");
    } else if (unknown.empty()) {
      unknown = arg;
    }
  }
  return true;
}

Subcommand add_diff_command(CLI::App& root) {
  auto o = std::make_shared<DiffOptions>();
  CLI::App* cmd = root.add_subcommand(
      "diff",
      "Compare two images numerically (OIIO idiff's thresholds and report; idiff's spellings "
      "such as -fail, -hardfail work too). Exit code: 0 PASS, 1 WARNING, 2 FAILURE, 3 different "
      "size, channels or MIP levels, 4 a file could not be read, 64 a usage error");
  cmd->add_option("A", o->a, "First image")->required();
  cmd->add_option("B", o->b, "Second image")->required();

  const double inf = std::numeric_limits<double>::infinity();
  const CLI::Validator threshold = number_in(0, inf, "NONNEGATIVE");
  const CLI::Validator percent = number_in(0, 100, "PERCENT");
  CompareThresholds& t = o->thresholds;
  cmd->add_option("--fail", t.fail, "Failure absolute difference threshold")
      ->check(threshold)
      ->capture_default_str();
  cmd->add_option("--failrelative", t.fail_relative,
                  "Failure relative threshold: |a-b| / mean(|a|,|b|) (0 = off)")
      ->check(threshold)
      ->capture_default_str();
  cmd->add_option("--failpercent", t.fail_percent, "Allow this percentage of failing pixels")
      ->check(percent)
      ->capture_default_str();
  cmd->add_option("--hardfail", t.hard_fail, "Fail if any one value differs by more than this")
      ->check(threshold)
      ->capture_default_str();
  cmd->add_option("--allowfailures", t.allow_failures,
                  "OK for this many pixels to differ by any amount")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--warn", t.warn, "Warning absolute difference threshold")
      ->check(threshold)
      ->capture_default_str();
  cmd->add_option("--warnrelative", t.warn_relative, "Warning relative threshold (0 = off)")
      ->check(threshold)
      ->capture_default_str();
  cmd->add_option("--warnpercent", t.warn_percent, "Allow this percentage of warning pixels")
      ->check(percent)
      ->capture_default_str();
  cmd->add_option("--hardwarn", t.hard_warn, "Warn if any one value differs by more than this")
      ->check(threshold)
      ->capture_default_str();

  // One argument split here rather than a CLI11 list, which would swallow A and B.
  cmd->add_option("--channels", o->channels_arg,
                  "Compare only these channels, e.g. R,G,B or N.X,N.Y (default: all, and both "
                  "files must have the same channels)")
      ->type_name("LIST");
  cmd->add_option("-o,--out", o->out, "Write the difference image (float EXR) to this file");
  cmd->add_flag("--od", o->out_only_if_different,
                "Write the difference image only when the images differ at all (idiff's -od: "
                "the max error is not 0)");
  cmd->add_flag("--abs", o->absolute,
                "Difference image of |a-b| rather than the signed difference a-b");
  cmd->add_option("--scale", o->scale, "Scale the difference image by this factor")
      ->check(CLI::Number)
      ->capture_default_str();
  cmd->add_flag("-q,--quiet", o->quiet, "Print only the verdict");
  cmd->add_flag("-p,--perceptual", o->perceptual,
                "Also run Yee's perceptual test (idiff -p): pixels a viewer would see differ "
                "fail as numeric failures do. Reads R,G,B (or a layer's); --idiff-compat runs "
                "idiff 2.4.7's own, which tests only colour (docs/conventions.md)");
  cmd->add_flag("-a,--all", o->all_levels,
                "Compare every MIP level too (idiff -a; every part of a multi-part EXR is "
                "always compared); with --idiff-compat, every subimage and MIP level as "
                "idiff does");
  cmd->add_flag("--idiff-compat", o->idiff_compat,
                "Read, compare, report and judge exactly as OIIO idiff 2.4.7 does: channels by "
                "index, no size check, 8-bit values as stored, warnings alone PASS, NaN as "
                "idiff counts it (docs/conventions.md)");

  return {cmd, [o] {
            o->channels = split_channels(o->channels_arg);
            return run_diff(*o);
          }};
}

}  // namespace inkpass::app
