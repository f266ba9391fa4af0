// file_kind.h — what a file on the command line is, from its first bytes and its name.
#pragma once
#include <filesystem>
#include <string>

namespace brdfkit::cli {

enum class FileKind { BrdfTable, Merl, HdrImage, SampleSet, MeasuredData, Unknown };

// Reads at most the first 64 bytes. A missing file is Unknown (the reader then names the error).
FileKind sniff_file_kind(const std::filesystem::path& file);
const char* to_string(FileKind kind);
// By extension, for outputs that do not exist yet.
FileKind output_kind(const std::filesystem::path& file);

}  // namespace brdfkit::cli
