#pragma once
// A whole file mapped read-only into memory: the raw camera files (.mraw, .cine) are read in
// place, a frame at a time, without copying the recording. Errors name the file.

#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace wingbeat {

class MappedFile {
 public:
  MappedFile() = default;
  // Maps the whole file; an empty file maps to size() 0 and data() nullptr.
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;

  const std::uint8_t* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const std::uint8_t* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace wingbeat
