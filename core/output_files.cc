#include "core/output_files.h"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include <unistd.h>

#include "core/error.h"

namespace wingbeat {
namespace fs = std::filesystem;

namespace {

const char* KindName(fs::file_type t) {
  switch (t) {
    case fs::file_type::directory: return "a directory";
    case fs::file_type::block: return "a block device";
    case fs::file_type::character: return "a character device";
    case fs::file_type::fifo: return "a pipe";
    case fs::file_type::socket: return "a socket";
    default: return "not a regular file";
  }
}

}  // namespace

void CheckOutputFile(const fs::path& path, bool force) {
  if (path.empty()) throw Error("an output path is empty");
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
    throw MakeError(path.string(), ": cannot write (", ec.message(), ")");
  if (st.type() != fs::file_type::not_found && st.type() != fs::file_type::none) {
    if (st.type() != fs::file_type::regular)
      throw MakeError(path.string(), ": is ", KindName(st.type()),
                      "; an output must be a regular file (it is never replaced)");
    if (!force) throw MakeError(path.string(), ": exists; pass --force to overwrite");
  }
  // The folder it goes in: made by the command where missing, but never through a file, and
  // the nearest one that exists writable (a read-only file system fails now, not after the work).
  fs::path dir = path.parent_path();
  for (; !dir.empty(); dir = dir.parent_path()) {
    const fs::file_status ds = fs::status(dir, ec);
    if (ec && ec != std::errc::no_such_file_or_directory && ec != std::errc::not_a_directory)
      throw MakeError(path.string(), ": cannot write into ", dir.string(), " (", ec.message(), ")");
    if (ds.type() == fs::file_type::directory) break;
    if (ds.type() != fs::file_type::not_found)
      throw MakeError(path.string(), ": ", dir.string(), " is not a folder");
    if (dir == dir.parent_path()) break;
  }
  const fs::path existing = dir.empty() ? fs::path(".") : dir;
  const int cause = access(existing.c_str(), W_OK | X_OK) == 0 ? 0 : errno;
  if (cause == EROFS || cause == EACCES)
    throw MakeError(path.string(), ": cannot write into ", existing.string(), " (",
                    std::strerror(cause), ")");
}

void CheckOutputFiles(const std::vector<fs::path>& paths, bool force) {
  for (const fs::path& p : paths) CheckOutputFile(p, force);
}

std::vector<fs::path> ExistingFiles(const fs::path& folder, const std::string& prefix,
                                    const std::string& suffix) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) return out;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() >= prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(it->path());
  }
  return out;
}

fs::path TemporaryBeside(const fs::path& path) { return fs::path(path.string() + ".tmp"); }

void ReplaceWithTemporary(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  try {
    CheckOutputFile(path, /*force=*/true);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw MakeError(path.string(), ": cannot replace file (", ec.message(), ")");
  }
}

std::string TextDigest(const std::string& text) {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a, 64 bits
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char hex[32];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return std::string("fnv1a64:") + hex;
}

std::string FileDigest(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw MakeError(path.string(), ": cannot read file");
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return TextDigest(bytes.str());
}

}  // namespace wingbeat
