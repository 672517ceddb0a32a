#pragma once
// OpenEXR's streams over memory: the daemon reads environments and writes frames without files.
#include <OpenEXR/ImfIO.h>

#include <cstdint>
#include <span>
#include <vector>

namespace showroom {

// Reads `bytes`, which must outlive it; a read past the end throws Iex::InputExc (truncated).
class ExrMemoryIn : public Imf::IStream {
 public:
  explicit ExrMemoryIn(std::span<const uint8_t> bytes) : Imf::IStream("memory"), bytes_(bytes) {}
  bool read(char c[], int n) override;
  uint64_t tellg() override { return pos_; }
  void seekg(uint64_t pos) override { pos_ = pos; }

 private:
  std::span<const uint8_t> bytes_;
  uint64_t pos_ = 0;
};

// Appends to `out` (and writes over it where the encoder seeks back: the line offset table).
class ExrMemoryOut : public Imf::OStream {
 public:
  explicit ExrMemoryOut(std::vector<uint8_t>& out) : Imf::OStream("memory"), out_(out) {}
  void write(const char c[], int n) override;
  uint64_t tellp() override { return pos_; }
  void seekp(uint64_t pos) override { pos_ = pos; }

 private:
  std::vector<uint8_t>& out_;
  uint64_t pos_ = 0;
};

}  // namespace showroom
