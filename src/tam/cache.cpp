// The TAM cache (tam.h): generated TAMs keyed by tam_params_hash, so a Hatch node evaluated
// for every frame of a sequence generates its TAM once (Gaffer's hash-then-compute). In memory
// for the process; optionally also in a folder, one binary file per parameter hash, read
// back in later processes. A file that does not match its parameters exactly (another
// generator version, a hash collision, a truncated write) is ignored and regenerated.

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <fstream>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <unordered_map>

#include "tam/tam.h"
#include "tam/version.h"

namespace inkpass::tam {
namespace {

namespace fs = std::filesystem;
using TamPtr = std::shared_ptr<const Tam>;

struct Entry {
  std::string key;  // canonical parameter JSON: equal hashes of unequal parameters never mix
  std::shared_future<TamPtr> tam;
};

std::mutex g_mutex;
std::unordered_map<std::uint64_t, std::vector<Entry>> g_entries;
fs::path g_disk_dir;

constexpr char kMagic[8] = {'I', 'N', 'K', 'T', 'A', 'M', '0', '1'};

class Writer {
 public:
  explicit Writer(std::ofstream& out) : out_(out) {}
  template <class T>
  void put(const T& v) {
    out_.write(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void put_plane(const Plane& p) {
    for (int y = 0; y < p.height(); ++y)
      out_.write(reinterpret_cast<const char*>(p.row(y)),
                 std::streamsize(sizeof(float)) * p.width());
  }

 private:
  std::ofstream& out_;
};

class Reader {
 public:
  explicit Reader(std::ifstream& in) : in_(in) {}
  template <class T>
  T get() {
    T v{};
    in_.read(reinterpret_cast<char*>(&v), sizeof(T));
    return v;
  }
  Plane get_plane(int size) {
    Plane p(size, size);
    for (int y = 0; y < size; ++y)
      in_.read(reinterpret_cast<char*>(p.row(y)), std::streamsize(sizeof(float)) * size);
    return p;
  }
  bool ok() const { return bool(in_); }

 private:
  std::ifstream& in_;
};

fs::path cache_file(const fs::path& dir, std::uint64_t hash) {
  return dir / ("tam-" + tam_hash_hex(hash) + ".bin");
}

void save(const fs::path& dir, std::uint64_t hash, const std::string& key, const Tam& tam) {
  static std::atomic<int> counter{0};
  const fs::path final_path = cache_file(dir, hash);
  const fs::path temp = dir / ("." + final_path.filename().string() + "." +
                               std::to_string(::getpid()) + "-" + std::to_string(counter++));
  {
    std::error_code made;
    fs::create_directories(dir, made);  // a failure shows as the open failing
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out) return;  // the disk cache is an optimisation: a read-only folder only costs time
    Writer w(out);
    out.write(kMagic, sizeof(kMagic));
    w.put(hash);
    w.put(std::uint32_t(key.size()));
    out.write(key.data(), std::streamsize(key.size()));
    for (int t = 0; t < tam.tones(); ++t) w.put(tam.targets[size_t(t)]);
    for (int t = 0; t < tam.tones(); ++t)
      for (int l = 0; l < tam.levels(); ++l) {
        w.put(tam.measured_tone[size_t(t)][size_t(l)]);
        w.put_plane(tam.images[size_t(t)][size_t(l)]);
      }
    for (int l = 0; l < tam.levels(); ++l) w.put_plane(tam.threshold[size_t(l)]);
    w.put(std::uint64_t(tam.strokes.size()));
    for (const Stroke& s : tam.strokes) {
      w.put(s.shape);
      for (int l = 0; l < tam.levels(); ++l) w.put(std::int32_t(s.first_tone[size_t(l)]));
    }
    out.write(kMagic, sizeof(kMagic));  // a complete file ends with the magic again
    if (!out) {
      out.close();
      std::error_code ec;
      fs::remove(temp, ec);
      return;
    }
  }
  std::error_code ec;
  fs::rename(temp, final_path, ec);
  if (ec) fs::remove(temp, ec);
}

TamPtr load(const fs::path& dir, std::uint64_t hash, const std::string& key,
            const TamParams& params) {
  std::ifstream in(cache_file(dir, hash), std::ios::binary);
  if (!in) return nullptr;
  Reader r(in);
  char magic[8];
  in.read(magic, sizeof(magic));
  if (!in || std::memcmp(magic, kMagic, sizeof(magic)) != 0) return nullptr;
  if (r.get<std::uint64_t>() != hash) return nullptr;
  const auto key_size = r.get<std::uint32_t>();
  if (!in || key_size != key.size()) return nullptr;
  std::string stored(key_size, '\0');
  in.read(stored.data(), std::streamsize(key_size));
  if (!in || stored != key) return nullptr;
  auto tam = std::make_shared<Tam>();
  tam->params = params;
  const int tones = params.tones, levels = int(params.sizes.size());
  for (int t = 0; t < tones; ++t) tam->targets.push_back(r.get<double>());
  tam->images.resize(size_t(tones));
  tam->measured_tone.resize(size_t(tones));
  for (int t = 0; t < tones; ++t)
    for (int l = 0; l < levels; ++l) {
      tam->measured_tone[size_t(t)].push_back(r.get<double>());
      tam->images[size_t(t)].push_back(r.get_plane(params.sizes[size_t(l)]));
    }
  for (int l = 0; l < levels; ++l) tam->threshold.push_back(r.get_plane(params.sizes[size_t(l)]));
  const auto strokes = r.get<std::uint64_t>();
  // Bounded by the file's own size: each stroke takes more than 48 bytes.
  std::error_code ec;
  const auto file_size = fs::file_size(cache_file(dir, hash), ec);
  if (!r.ok() || ec || strokes > file_size / sizeof(StrokeShape)) return nullptr;
  tam->strokes.resize(size_t(strokes));
  for (Stroke& s : tam->strokes) {
    s.shape = r.get<StrokeShape>();
    for (int l = 0; l < levels; ++l) s.first_tone.push_back(r.get<std::int32_t>());
  }
  in.read(magic, sizeof(magic));
  if (!in || std::memcmp(magic, kMagic, sizeof(magic)) != 0) return nullptr;
  return tam;
}

}  // namespace

void set_tam_disk_cache(const fs::path& dir) {
  std::lock_guard lock(g_mutex);
  g_disk_dir = dir;
}

void clear_tam_memory_cache() {
  std::lock_guard lock(g_mutex);
  g_entries.clear();
}

std::shared_ptr<const Tam> cached_tam(const TamParams& params) {
  validate(params);
  const std::uint64_t hash = tam_params_hash(params);
  const std::string key = std::string(kGeneratorVersion) + "\n" + tam_params_to_json(params).dump();
  std::promise<TamPtr> promise;
  std::shared_future<TamPtr> future;
  fs::path disk_dir;
  bool generate_here = true;
  {
    std::lock_guard lock(g_mutex);
    auto& bucket = g_entries[hash];
    for (const Entry& e : bucket) {
      if (e.key == key) {
        future = e.tam;
        generate_here = false;
      }
    }
    if (generate_here) {
      future = promise.get_future().share();
      bucket.push_back({key, future});
      disk_dir = g_disk_dir;
    }
  }
  if (!generate_here) return future.get();  // ready, or being generated by another thread
  try {
    TamPtr tam = disk_dir.empty() ? nullptr : load(disk_dir, hash, key, params);
    if (!tam) {
      tam = std::make_shared<const Tam>(generate_tam(params));
      if (!disk_dir.empty()) save(disk_dir, hash, key, *tam);
    }
    promise.set_value(tam);
    return tam;
  } catch (...) {
    promise.set_exception(std::current_exception());
    std::lock_guard lock(g_mutex);  // a later call tries again
    auto& bucket = g_entries[hash];
    std::erase_if(bucket, [&](const Entry& e) { return e.key == key; });
    throw;
  }
}

}  // namespace inkpass::tam
