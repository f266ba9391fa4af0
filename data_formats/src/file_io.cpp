#include <brdfkit/data_formats/file_io.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <utility>

#include <algorithm>
#include <cctype>

namespace brdfkit {
namespace {

std::string os_error(const std::string& what, const std::filesystem::path& file) {
    return what + " '" + file.string() + "': " + std::strerror(errno);
}

class FileDescriptor {
  public:
    explicit FileDescriptor(int fd) : fd_(fd) {}
    ~FileDescriptor() {
        if (fd_ >= 0) ::close(fd_);
    }
    FileDescriptor(const FileDescriptor&) = delete;
    FileDescriptor& operator=(const FileDescriptor&) = delete;
    int get() const { return fd_; }
    int release() { return std::exchange(fd_, -1); }

  private:
    int fd_;
};

}  // namespace

Result<std::string> read_file_bytes(const std::filesystem::path& file, uint64_t max_bytes) {
    FileDescriptor fd(::open(file.c_str(), O_RDONLY | O_CLOEXEC));
    if (fd.get() < 0) {
        const ErrorCode code = errno == ENOENT ? ErrorCode::NotFound : ErrorCode::Io;
        return unexpected(code, os_error("cannot open", file));
    }
    struct stat st {};
    if (::fstat(fd.get(), &st) != 0) return unexpected(ErrorCode::Io, os_error("cannot stat", file));
    if (S_ISDIR(st.st_mode))
        return unexpected(ErrorCode::InvalidArgument, "'" + file.string() + "' is a folder, not a file");
    if (uint64_t(st.st_size) > max_bytes)
        return unexpected(ErrorCode::LimitExceeded,
                          "'" + file.string() + "' is " + std::to_string(st.st_size) +
                              " bytes, above the reader's limit of " + std::to_string(max_bytes));
    std::string bytes;
    bytes.resize(size_t(st.st_size));
    size_t got = 0;
    while (got < bytes.size()) {
        const ssize_t n = ::read(fd.get(), bytes.data() + got, bytes.size() - got);
        if (n < 0) {
            if (errno == EINTR) continue;
            return unexpected(ErrorCode::Io, os_error("cannot read", file));
        }
        if (n == 0) break;  // the file shrank while we read it
        got += size_t(n);
    }
    bytes.resize(got);
    return bytes;
}

Result<void> write_file_atomic(const std::filesystem::path& file, std::string_view bytes) {
    const std::filesystem::path tmp = file.string() + ".tmp." + std::to_string(::getpid());
    {
        FileDescriptor fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644));
        if (fd.get() < 0) return unexpected(ErrorCode::Io, os_error("cannot create", tmp));
        size_t put = 0;
        while (put < bytes.size()) {
            const ssize_t n = ::write(fd.get(), bytes.data() + put, bytes.size() - put);
            if (n < 0) {
                if (errno == EINTR) continue;
                const std::string msg = os_error("cannot write", file);
                ::unlink(tmp.c_str());
                return unexpected(ErrorCode::Io, msg);
            }
            put += size_t(n);
        }
        if (::fsync(fd.get()) != 0) {
            const std::string msg = os_error("cannot sync", file);
            ::unlink(tmp.c_str());
            return unexpected(ErrorCode::Io, msg);
        }
    }
    if (::rename(tmp.c_str(), file.c_str()) != 0) {
        const std::string msg = os_error("cannot replace", file);
        ::unlink(tmp.c_str());
        return unexpected(ErrorCode::Io, msg);
    }
    return sync_parent_folder(file);
}

Result<void> sync_folder(const std::filesystem::path& dir) {
    FileDescriptor dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
    if (dfd.get() < 0) return unexpected(ErrorCode::Io, os_error("cannot open the folder", dir) + " (to sync it)");
    if (::fsync(dfd.get()) != 0 && errno != EINVAL && errno != ENOTSUP)
        return unexpected(ErrorCode::Io, os_error("cannot sync the folder", dir));
    return {};
}

Result<void> sync_parent_folder(const std::filesystem::path& path) {
    const std::filesystem::path dir = path.parent_path();
    return sync_folder(dir.empty() ? std::filesystem::path(".") : dir);
}

std::string lower_extension(const std::filesystem::path& file) {
    std::string ext = file.extension().string();
    if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return ext;
}

}  // namespace brdfkit
