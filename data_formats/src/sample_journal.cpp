// sample_journal.cpp — the fsync-per-row journal of sample_set.h: created with its header
// lines under an exclusive lock, reopened after a crash with a torn last row cut off, and
// appended one write(2) and fsync per row.
#include <brdfkit/core/log.h>
#include <brdfkit/data_formats/file_io.h>
#include <brdfkit/data_formats/sample_set.h>

#include "sample_set_rows.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

namespace brdfkit {
namespace {

constexpr Logger kLog("data_formats");

std::string os_error(const std::string& what, const std::filesystem::path& file) {
    return what + " '" + file.string() + "': " + std::strerror(errno);
}

Result<void> write_all(int fd, std::string_view bytes, const std::filesystem::path& file) {
    size_t put = 0;
    while (put < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + put, bytes.size() - put);
        if (n < 0) {
            if (errno == EINTR) continue;
            return unexpected(ErrorCode::Io, os_error("cannot write", file));
        }
        put += size_t(n);
    }
    return {};
}

}  // namespace

using internal::append_row;
using internal::bands_json;
using internal::first_line;
using internal::header_row_for;
using internal::validate_bands;
using internal::validate_sample;

SampleJournal::SampleJournal(SampleJournal&& o) noexcept
    : path_(std::move(o.path_)),
      metadata_(std::move(o.metadata_)),
      bands_(std::move(o.bands_)),
      fd_(std::exchange(o.fd_, -1)),
      count_(o.count_),
      next_index_(o.next_index_),
      size_bytes_(o.size_bytes_),
      broken_(o.broken_) {}

SampleJournal& SampleJournal::operator=(SampleJournal&& o) noexcept {
    if (this != &o) {
        if (fd_ >= 0) ::close(fd_);
        path_ = std::move(o.path_);
        metadata_ = std::move(o.metadata_);
        bands_ = std::move(o.bands_);
        fd_ = std::exchange(o.fd_, -1);
        count_ = o.count_;
        next_index_ = o.next_index_;
        size_bytes_ = o.size_bytes_;
        broken_ = o.broken_;
    }
    return *this;
}

SampleJournal::~SampleJournal() {
    if (fd_ >= 0) ::close(fd_);  // closing releases the flock
}

Result<SampleJournal> SampleJournal::create(const std::filesystem::path& file, nlohmann::json metadata,
                                            std::vector<Band> bands) {
    auto valid = validate_bands(bands);
    if (!valid) return unexpected(valid.error().code, file.string() + ": " + valid.error().message);
    auto line1 = first_line(metadata, bands);
    if (!line1) return unexpected(line1.error().code, file.string() + ": " + line1.error().message);
    const std::string head = *line1 + header_row_for(bands) + "\n";

    SampleJournal j;
    j.fd_ = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_APPEND | O_CLOEXEC, 0644);
    if (j.fd_ < 0) {
        if (errno == EEXIST)
            return unexpected(ErrorCode::Io, "cannot create journal '" + file.string() +
                                                 "': it already exists (resume it with open_append)");
        return unexpected(ErrorCode::Io, os_error("cannot create journal", file));
    }
    // From here on a failure removes the file again, so a half-written head never blocks the
    // next create() nor poses as a journal.
    auto fail = [&](const std::string& what) {
        const Error e{ErrorCode::Io, os_error(what, file)};
        ::unlink(file.c_str());
        return e;
    };
    if (::flock(j.fd_, LOCK_EX | LOCK_NB) != 0) return fail("cannot lock journal");
    if (!write_all(j.fd_, head, file)) return fail("cannot write journal");
    if (::fsync(j.fd_) != 0) return fail("cannot sync journal");
    if (auto synced = sync_parent_folder(file); !synced) {  // the new name must survive a crash too
        ::unlink(file.c_str());
        return synced.error();
    }
    j.path_ = file;
    j.metadata_ = std::move(metadata);
    j.metadata_["units"] = "1/sr";
    j.metadata_["bands"] = bands_json(bands);
    j.bands_ = std::move(bands);
    j.size_bytes_ = head.size();
    return j;
}

Result<SampleJournal> SampleJournal::open_append(const std::filesystem::path& file,
                                                 SampleReadReport* report, SampleSet* existing) {
    SampleJournal j;
    j.fd_ = ::open(file.c_str(), O_RDWR | O_APPEND | O_CLOEXEC);
    if (j.fd_ < 0) {
        const ErrorCode code = errno == ENOENT ? ErrorCode::NotFound : ErrorCode::Io;
        return unexpected(code, os_error("cannot open journal", file));
    }
    // Lock before reading, so a journal still being appended by another run is refused rather
    // than read half-written.
    if (::flock(j.fd_, LOCK_EX | LOCK_NB) != 0)
        return unexpected(ErrorCode::Io, os_error("cannot lock journal (is another run using it?)", file));
    struct stat st {};
    if (::fstat(j.fd_, &st) != 0) return unexpected(ErrorCode::Io, os_error("cannot stat journal", file));
    if (!S_ISREG(st.st_mode))
        return unexpected(ErrorCode::InvalidArgument, "'" + file.string() + "' is not a regular file");
    if (uint64_t(st.st_size) > kMaxFileBytes)
        return unexpected(ErrorCode::LimitExceeded, str(file.string(), ": journal is ", st.st_size,
                                                        " bytes, above the limit of ", kMaxFileBytes));
    std::string text(size_t(st.st_size), '\0');
    size_t got = 0;
    while (got < text.size()) {
        const ssize_t n = ::pread(j.fd_, text.data() + got, text.size() - got, off_t(got));
        if (n < 0) {
            if (errno == EINTR) continue;
            return unexpected(ErrorCode::Io, os_error("cannot read journal", file));
        }
        if (n == 0) break;
        got += size_t(n);
    }
    text.resize(got);
    SampleReadReport rep;
    auto set = parse_sample_set(text, file.string(), &rep);
    if (!set) return set.error();
    if (rep.dropped_torn_row) {
        // Cut the torn tail so the next row starts on a line of its own.
        if (::ftruncate(j.fd_, off_t(rep.valid_bytes)) != 0 || ::fsync(j.fd_) != 0)
            return unexpected(ErrorCode::Io, os_error("cannot truncate the torn last row of journal", file));
        kLog.info(str(file.string(), ": truncated the torn last row to ", rep.valid_bytes, " bytes"));
    }
    j.path_ = file;
    j.metadata_ = set->metadata;
    j.bands_ = set->bands;
    j.count_ = int64_t(set->samples.size());
    for (const Sample& s : set->samples) j.next_index_ = std::max(j.next_index_, s.index + 1);
    j.size_bytes_ = rep.valid_bytes;
    if (report) *report = rep;
    if (existing) *existing = std::move(*set);
    return j;
}

Result<void> SampleJournal::append(const Sample& sample) {
    if (fd_ < 0) return unexpected(ErrorCode::InvalidArgument, "append on a closed (moved-from) journal");
    if (broken_)
        return unexpected(ErrorCode::Io, path_.string() + ": an earlier append failed and could not be "
                                                          "undone; reopen the journal with open_append");
    auto valid = validate_sample(sample, bands_.size());
    if (!valid) return unexpected(valid.error().code, path_.string() + ": " + valid.error().message);
    std::string row;
    append_row(row, sample);
    // One write(2) for the whole line on an O_APPEND descriptor; a short write is continued, and a
    // failure cuts the file back so no partial row is left for the next append to run into.
    auto written = write_all(fd_, row, path_);
    if (!written || ::fsync(fd_) != 0) {
        const Error err = written ? Error{ErrorCode::Io, os_error("cannot sync journal", path_)} : written.error();
        if (::ftruncate(fd_, off_t(size_bytes_)) != 0 || ::fsync(fd_) != 0) broken_ = true;
        return err;
    }
    size_bytes_ += row.size();
    ++count_;
    next_index_ = std::max(next_index_, sample.index + 1);
    return {};
}

}  // namespace brdfkit
