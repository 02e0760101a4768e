// Recycled sample memory: the operators' whole-volume temporaries and output fields reuse
// buffers that are already mapped, instead of paying a fresh allocation's zeroing and page
// faults on every call (measured: more than a 3x3x3 mean itself costs).
// Depends on: renderer/volume (Field).
#pragma once
#include <cstddef>
#include <memory>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie::filters {

// A buffer of exactly `bytes` bytes with unspecified contents, recycled when one fits.
std::vector<std::byte> take_bytes(std::size_t bytes);
// Gives a buffer back to the pool (freed instead when the pool is full).
void recycle_bytes(std::vector<std::byte>&& bytes);
// Bytes the pool's idle buffers hold: memory of the process that no field owns.
std::size_t pooled_bytes();
// The most the idle buffers may hold (512 MiB unless set); a smaller one frees buffers now.
void set_pool_capacity(std::size_t bytes);
std::size_t pool_capacity();
// Frees every idle buffer (a server with nothing to compute gives the memory back); answers the
// bytes freed.
std::size_t release_pooled();

// An uninitialised float32 field of this shape with a fresh id (samples from take_bytes()).
Field make_float_field(const Dims& dims, const Spacing& spacing);
// Computes the range (on all cores), assigns a fresh id and shares the field so that its
// samples go back to the pool when the last owner lets go.
std::shared_ptr<const Field> share_float_field(Field&& field);

// An uninitialised scratch buffer of `count` floats, recycled when destroyed.
class Scratch {
 public:
  explicit Scratch(std::size_t count) : bytes_(take_bytes(count * sizeof(float))) {}
  ~Scratch() { recycle_bytes(std::move(bytes_)); }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  float* data() { return reinterpret_cast<float*>(bytes_.data()); }

 private:
  std::vector<std::byte> bytes_;
};

}  // namespace ivie::filters
