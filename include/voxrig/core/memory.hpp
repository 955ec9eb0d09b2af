#pragma once
// The memory budget: a bound on the voxel storage a process holds at once.
//
// Every volume, distance field and mask lives in VoxelAllocator storage, which counts the bytes it
// holds and refuses an allocation that would take the total over the budget, before the
// allocation happens. So a 600-byte header that claims 4096^3 float voxels is refused with a
// message that says how much it would need, instead of taking the machine's memory or dying in
// the kernel's OOM killer. The default budget is 90% of the machine's RAM (or of the cgroup's
// memory limit, when one is set); the CLI sets it with --max-memory.
//
// Structures that are not voxel storage (skeletons, tree nodes) are small next to their volume;
// code that builds one from a number a user or a file gave checks it with check_memory first.
#include <cstdint>
#include <string>
#include <string_view>

#include "voxrig/core/error.hpp"

namespace voxrig {

/// An allocation refused by the memory budget (a kind of InvalidData: the input asks for more
/// than this machine allows).
class OverBudget : public InvalidData {
 public:
  using InvalidData::InvalidData;
};

/// The budget in bytes (the default until set_memory_budget is called).
std::uint64_t memory_budget();
/// Sets the budget; 0 restores the default.
void set_memory_budget(std::uint64_t bytes);
/// 90% of the machine's RAM, or of the cgroup memory limit when that is smaller.
std::uint64_t default_memory_budget();
/// Voxel storage held now, in bytes.
std::uint64_t memory_in_use();

/// Throws OverBudget unless `bytes` more fit the budget now. `what` names the allocation
/// ("a 512x512x300 volume of 2-byte voxels").
void check_memory(std::uint64_t bytes, std::string_view what);

/// a * b, or InvalidData("... overflows") when it does not fit 64 bits.
std::uint64_t checked_mul(std::uint64_t a, std::uint64_t b, std::string_view what);
/// Bytes of an nx*ny*nz grid of `elem`-byte voxels, checked for overflow (dims must be >= 0).
std::uint64_t grid_bytes(std::int64_t nx, std::int64_t ny, std::int64_t nz, std::uint64_t elem);

/// "1.5 GiB", "512 MiB", "900 B".
std::string format_bytes(std::uint64_t bytes);
/// "8G", "8GiB", "512M", "1.5g", "4096" (bytes); K/M/G/T are powers of 1024. Throws InvalidArgument.
std::uint64_t parse_bytes(std::string_view text);

namespace detail {
/// Called by VoxelAllocator: counts `bytes` or throws OverBudget.
void reserve_voxel_bytes(std::uint64_t bytes);
void release_voxel_bytes(std::uint64_t bytes) noexcept;
}  // namespace detail

}  // namespace voxrig
