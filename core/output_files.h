#pragma once
// Output files: every file a command writes is checked before any work starts, and written so
// that a failure (a full disk, a killed process) leaves the old file or nothing, never half a
// file and never a stray temporary.

#include <filesystem>
#include <string>
#include <vector>

namespace wingbeat {

// Throws wingbeat::Error naming the path where it cannot be written as a regular file: it
// exists and `force` is false; it is a directory, a device, a pipe or a socket (never
// replaced, even with `force`); it is a symbolic link loop; its folder is not a folder.
void CheckOutputFile(const std::filesystem::path& path, bool force);
void CheckOutputFiles(const std::vector<std::filesystem::path>& paths, bool force);
// The regular files in `folder` whose names start with `prefix` and end with `suffix` (the
// outputs a writer of numbered or named files would replace); empty when it does not exist.
std::vector<std::filesystem::path> ExistingFiles(const std::filesystem::path& folder,
                                                 const std::string& prefix,
                                                 const std::string& suffix);

// `path` + ".tmp": where WriteTextFileAtomically and the other atomic writers write first.
std::filesystem::path TemporaryBeside(const std::filesystem::path& path);
// Renames the finished temporary `tmp` onto `path` (CheckOutputFile's rules with force); on
// failure removes `tmp` and throws naming `path`.
void ReplaceWithTemporary(const std::filesystem::path& tmp, const std::filesystem::path& path);

// A digest of the file's bytes ("fnv1a64:" + 16 hex digits), to tell whether two runs read the
// same input. Throws naming the file when it cannot be read.
std::string FileDigest(const std::filesystem::path& path);
// The same digest of a string.
std::string TextDigest(const std::string& text);

}  // namespace wingbeat
