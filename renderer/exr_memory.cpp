#include "exr_memory.h"

#include <Iex.h>

#include <cstring>

namespace showroom {

bool ExrMemoryIn::read(char c[], int n) {
  if (n < 0 || pos_ > bytes_.size() || uint64_t(n) > bytes_.size() - pos_) throw Iex::InputExc("the file is truncated");
  std::memcpy(c, bytes_.data() + pos_, size_t(n));
  pos_ += uint64_t(n);
  return pos_ < bytes_.size();
}

void ExrMemoryOut::write(const char c[], int n) {
  if (n <= 0) return;
  if (pos_ + uint64_t(n) > out_.size()) out_.resize(size_t(pos_) + size_t(n));
  std::memcpy(out_.data() + pos_, c, size_t(n));
  pos_ += uint64_t(n);
}

}  // namespace showroom
