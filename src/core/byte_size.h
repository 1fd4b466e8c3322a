#pragma once
// Sizes in bytes as people write and read them: "16G", "512M", "1.5GiB", "800000000"; and
// the memory this process may use (the machine's, or its cgroup's limit).

#include <cstddef>
#include <optional>
#include <string>

namespace inkpass {

// "4G", "4096M", "4.5GiB", "7g", "4294967296", "100B": K, M, G, T are powers of 1024 (with
// an optional "iB"); no unit or "B" is bytes. Nullopt for anything else, a
// negative, NaN, or more than 9e18 bytes.
std::optional<size_t> parse_byte_size(const std::string& text);

// "8.0 GiB", "512 MiB", "100 B": whole units below GiB, one decimal from GiB up.
std::string describe_bytes(size_t bytes);

// The physical memory, or less when this process's cgroup v2 (a Slurm job, a container)
// sets memory.max on it or on an ancestor.
size_t memory_available_to_process();

}  // namespace inkpass
