// render_mpi.cpp — renders split over MPI ranks, with checkpoints (render_mpi.h). The one file
// of brdfkit that includes mpi.h; without BRDFKIT_HAVE_MPI it still renders one process with
// checkpoints and refuses MPI with kBuiltWithoutMpi.
#include "render_mpi.h"

#include <brdfkit/core/hash.h>
#include <brdfkit/core/log.h>
#include <brdfkit/core/text.h>

#ifdef BRDFKIT_HAVE_MPI
#include <mpi.h>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <system_error>
#include <vector>

namespace brdfkit::cli {

namespace {

const Logger kLog("render");

int env_int(const char* name) {
    const char* v = std::getenv(name);
    if (!v || !*v) return 0;
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    return end && *end == '\0' && n > 0 && n < (1 << 24) ? int(n) : 0;
}

// FNV-1a 64 over the bytes of every setting that changes the samples a rank draws or where it
// puts them (everything of RenderOptions but spp, time budget and threads, plus the image size
// and the rank count, which decides the tile shares), each as 8 bytes, least significant first.
uint64_t settings_hash(const RenderScene& scene, const RenderOptions& o, int ranks) {
    Fnv1a64 h;
    h.add_le(scene.camera().width());
    h.add_le(scene.camera().height());
    h.add_le(o.max_depth);
    h.add_le(o.rr_depth);
    h.add_le(int64_t(o.strategy));
    h.add_le(o.env_compensation);
    h.add_le(o.keep_variance);
    h.add_le(o.stratified);
    h.add_le(o.tile_size);
    h.add_le(ranks);
    return h.value();
}

// BRDFKIT_TEST_FAIL_RANK="R" or "R:K" (render_mpi.h): {R, K}, or {-1, 0} when unset.
std::pair<int, int> injected_failure() {
    const char* v = std::getenv("BRDFKIT_TEST_FAIL_RANK");
    if (!v || !*v) return {-1, 0};
    int rank = -1, after = 0;
    if (std::sscanf(v, "%d:%d", &rank, &after) < 1) return {-1, 0};
    return {rank, std::max(0, after)};
}

#ifdef BRDFKIT_HAVE_MPI
constexpr int kTagProgress = 11;

// A film's sums to rank 0, MPI_SUM, in chunks (MPI counts are int; smaller messages also bound
// the library's temporary buffers).
template <typename T>
void reduce_to_root(std::vector<T>& values, MPI_Datatype type, bool root) {
    constexpr size_t kChunk = size_t(1) << 24;
    for (size_t i = 0; i < values.size(); i += kChunk) {
        const int count = int(std::min(kChunk, values.size() - i));
        if (root) MPI_Reduce(MPI_IN_PLACE, values.data() + i, count, type, MPI_SUM, 0, MPI_COMM_WORLD);
        else MPI_Reduce(values.data() + i, nullptr, count, type, MPI_SUM, 0, MPI_COMM_WORLD);
    }
}
#endif

}  // namespace

bool mpi_built() {
#ifdef BRDFKIT_HAVE_MPI
    return true;
#else
    return false;
#endif
}

int mpi_launch_size() {
    if (const int n = env_int("OMPI_COMM_WORLD_SIZE")) return n;
    return env_int("PMI_SIZE");
}

Result<std::unique_ptr<RenderRanks>> RenderRanks::start(bool use_mpi) {
    std::unique_ptr<RenderRanks> r(new RenderRanks());
    if (!use_mpi) return r;
#ifdef BRDFKIT_HAVE_MPI
    int provided = 0;
    // Funneled: only this (main) thread calls MPI; TBB's workers only render.
    if (MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return unexpected(ErrorCode::Unsupported, "MPI_Init_thread failed");
    r->mpi_ = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &r->rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &r->size_);
    if (provided < MPI_THREAD_FUNNELED) kLog.warning("the MPI library does not promise MPI_THREAD_FUNNELED");
    return r;
#else
    return unexpected(ErrorCode::Unsupported, kBuiltWithoutMpi);
#endif
}

RenderRanks::~RenderRanks() {
#ifdef BRDFKIT_HAVE_MPI
    int finalized = 1;
    if (mpi_ && MPI_Finalized(&finalized) == MPI_SUCCESS && !finalized) MPI_Finalize();
#endif
}

void RenderRanks::fail(const std::string& message) const {
    if (size_ > 1) std::fprintf(stderr, "brdfkit: error: rank %d of %d failed: %s\n", rank_, size_, message.c_str());
    else std::fprintf(stderr, "brdfkit: error: %s\n", message.c_str());
    std::fflush(stderr);
#ifdef BRDFKIT_HAVE_MPI
    // Ends every rank: the launcher sees the abort and stops the others (which may be waiting
    // in a collective for this one).
    if (mpi_) MPI_Abort(MPI_COMM_WORLD, 1);
#endif
    std::exit(1);
}

Result<RankRenderOutcome> RenderRanks::render(const RenderScene& scene, const RenderOptions& options,
                                              const RankRenderOptions& job, const ProgressCallback& progress) {
    if (options.time_budget_s > 0)
        return unexpected(ErrorCode::InvalidArgument,
                          "a time budget (--time) cannot be split over ranks or checkpointed: give --spp");
    if (options.spp < 1) return unexpected(ErrorCode::InvalidArgument, str("spp ", options.spp, " must be >= 1"));
    const int spp = options.spp;
    FilmKey key = job.key;
    key.settings_hash = settings_hash(scene, options, size_);
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };

    Film film = make_film(scene, options, TileShare{rank_, size_});
    std::filesystem::path checkpoint;
    if (!job.checkpoint_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(job.checkpoint_dir, ec);
        if (ec) return unexpected(ErrorCode::Io, str(job.checkpoint_dir.string(), ": cannot create the checkpoint folder: ", ec.message()));
        checkpoint = job.checkpoint_dir / str("film-rank", rank_, "-of-", size_, ".bkfilm");
        if (std::filesystem::exists(checkpoint, ec)) {
            auto loaded = read_film_file(checkpoint, key);
            if (!loaded) return unexpected(loaded.error());
            if (loaded->share.index != rank_ || loaded->share.count != size_ || loaded->tile_size != film.tile_size ||
                loaded->width != film.width || loaded->height != film.height ||
                loaded->keeps_variance() != film.keeps_variance() || loaded->has_catcher() != film.has_catcher())
                return unexpected(ErrorCode::Malformed, str(checkpoint.string(), ": ", loaded->to_string(), " is not ",
                                                            film.to_string()));
            if (loaded->spp > spp)
                return unexpected(ErrorCode::InvalidArgument, str(checkpoint.string(), ": the checkpoint holds ", loaded->spp,
                                                                  " spp, more than the ", spp, " asked for"));
            film = std::move(*loaded);
            if (film.spp > 0) kLog.info(str("rank ", rank_, ": resuming from ", checkpoint.filename().string(), " at ",
                                            film.spp, " of ", spp, " spp"));
        }
    }
    const int resumed = film.spp;
    const auto [fail_rank, fail_after] = injected_failure();
    const int passes = std::clamp(job.passes, 1, spp);
    auto boundary = [&](int k) { return int(int64_t(k) * spp / passes); };

    // Progress of all ranks on rank 0: every rank sends {its spp done, first message?} to rank
    // 0 with non-blocking sends after loading its checkpoint and after each pass; rank 0 reads
    // them between its own passes and, once done, until every rank has reported all spp.
    std::vector<int64_t> done(size_t(size_), 0);
    int64_t resumed_total = 0;
    const std::string stage = size_ > 1 ? str("rendering (", size_, " ranks)") : std::string("rendering");
    auto report = [&](int64_t own_partial) {
        if (!progress || !root()) return;
        int64_t sum = own_partial;
        for (int r = 1; r < size_; ++r) sum += done[size_t(r)];
        progress(Progress{stage, sum + film.spp, int64_t(size_) * spp, -1, resumed_total});
    };
#ifdef BRDFKIT_HAVE_MPI
    std::deque<std::array<int, 2>> send_buffers;  // deque: elements never move while in flight
    std::vector<MPI_Request> requests;
    auto announce = [&](bool first) {
        if (!mpi_ || root()) return;
        send_buffers.push_back({film.spp, first ? 1 : 0});
        requests.emplace_back();
        MPI_Isend(send_buffers.back().data(), 2, MPI_INT, 0, kTagProgress, MPI_COMM_WORLD, &requests.back());
    };
    std::vector<bool> started(size_t(size_), false);
    auto take = [&](const MPI_Status& status, const std::array<int, 2>& msg) {
        done[size_t(status.MPI_SOURCE)] = msg[0];
        if (msg[1] && !started[size_t(status.MPI_SOURCE)]) {
            started[size_t(status.MPI_SOURCE)] = true;
            resumed_total += msg[0];
        }
    };
    auto poll = [&] {
        if (!mpi_ || !root()) return;
        for (;;) {
            int flag = 0;
            MPI_Status status;
            MPI_Iprobe(MPI_ANY_SOURCE, kTagProgress, MPI_COMM_WORLD, &flag, &status);
            if (!flag) return;
            std::array<int, 2> msg{};
            MPI_Recv(msg.data(), 2, MPI_INT, status.MPI_SOURCE, kTagProgress, MPI_COMM_WORLD, &status);
            take(status, msg);
        }
    };
#else
    auto announce = [](bool) {};
    auto poll = [] {};
#endif
    resumed_total = resumed;
    announce(true);
    poll();
    report(0);

    int passes_done = 0;
    auto maybe_fail = [&]() -> Result<void> {
        if (fail_rank == rank_ && passes_done == fail_after)
            return unexpected(ErrorCode::InvalidArgument,
                              str("failure injected by BRDFKIT_TEST_FAIL_RANK after ", passes_done, " passes (test hook)"));
        return {};
    };
    for (int k = 1; k <= passes; ++k) {
        const int s1 = boundary(k);
        if (s1 <= film.spp) continue;  // resumed past this pass
        BRDFKIT_TRY(maybe_fail());
        const int s0 = film.spp;
        // Rank 0's own pass in progress, as the share of its tiles done × the pass's spp
        // (film.spp is still s0 while the pass runs).
        ProgressCallback inner;
        if (progress && root())
            inner = [&, s0, s1](const Progress& p) { report(p.total > 0 ? int64_t(s1 - s0) * p.done / p.total : 0); };
        BRDFKIT_TRY(render_samples(scene, options, s0, s1, film, inner));
        if (!checkpoint.empty()) BRDFKIT_TRY(write_film_file(film, key, checkpoint));
        ++passes_done;
        announce(false);
        poll();
        report(0);
    }
    BRDFKIT_TRY(maybe_fail());  // a failure asked for after the last pass

    RankRenderOutcome out;
    out.root = root();
    out.ranks = size_;
#ifdef BRDFKIT_HAVE_MPI
    if (mpi_) {
        if (root()) {
            // The other ranks' last messages (blocking: a rank that died ends the job through
            // the launcher, which stops this one too).
            auto all_done = [&] {
                for (int r = 1; r < size_; ++r)
                    if (done[size_t(r)] < spp) return false;
                return true;
            };
            while (!all_done()) {
                std::array<int, 2> msg{};
                MPI_Status status;
                MPI_Recv(msg.data(), 2, MPI_INT, MPI_ANY_SOURCE, kTagProgress, MPI_COMM_WORLD, &status);
                take(status, msg);
                report(0);
            }
        } else {
            MPI_Waitall(int(requests.size()), requests.data(), MPI_STATUSES_IGNORE);
        }
        out.render_seconds = elapsed();
        const double t0 = MPI_Wtime();
        reduce_to_root(film.radiance_sum, MPI_DOUBLE, root());
        reduce_to_root(film.luminance_sq_sum, MPI_DOUBLE, root());
        reduce_to_root(film.shadow_sum, MPI_DOUBLE, root());
        reduce_to_root(film.catcher_hits, MPI_INT32_T, root());
        int64_t rays = film.rays;
        int threads = film.threads;
        double seconds = film.seconds;
        MPI_Reduce(root() ? MPI_IN_PLACE : &rays, root() ? &rays : nullptr, 1, MPI_INT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
        MPI_Reduce(root() ? MPI_IN_PLACE : &threads, root() ? &threads : nullptr, 1, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD);
        MPI_Reduce(root() ? MPI_IN_PLACE : &seconds, root() ? &seconds : nullptr, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
        out.reduce_seconds = MPI_Wtime() - t0;
        if (!root()) return out;
        film.rays = rays;
        film.threads = threads;
        film.seconds = seconds;
    }
#endif
    if (!mpi_) out.render_seconds = elapsed();
    film.share = TileShare{};  // the merged film covers the whole image
    out.resumed_spp = resumed_total;
    out.film = std::move(film);
    return out;
}

}  // namespace brdfkit::cli
