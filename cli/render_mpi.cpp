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


// The checkpoint of this rank's share, DIR/film-rank<r>-of-<N>.bkfilm ("" without a checkpoint
// folder). When it exists, `film` becomes its contents: it must have this render's key and
// this share's layout, and hold at most `spp` samples per pixel.
Result<std::filesystem::path> resume_from_checkpoint(const RankRenderOptions& job, const FilmKey& key, int rank, int size,
                                                     int spp, Film& film) {
    if (job.checkpoint_dir.empty()) return std::filesystem::path();
    std::error_code ec;
    std::filesystem::create_directories(job.checkpoint_dir, ec);
    if (ec) return unexpected(ErrorCode::Io, str(job.checkpoint_dir.string(), ": cannot create the checkpoint folder: ", ec.message()));
    std::filesystem::path checkpoint = job.checkpoint_dir / str("film-rank", rank, "-of-", size, ".bkfilm");
    if (!std::filesystem::exists(checkpoint, ec)) return checkpoint;
    auto loaded = read_film_file(checkpoint, key);
    if (!loaded) return unexpected(loaded.error());
    if (loaded->share.index != rank || loaded->share.count != size || loaded->tile_size != film.tile_size ||
        loaded->width != film.width || loaded->height != film.height ||
        loaded->keeps_variance() != film.keeps_variance() || loaded->has_catcher() != film.has_catcher())
        return unexpected(ErrorCode::Malformed, str(checkpoint.string(), ": ", loaded->to_string(), " is not ",
                                                    film.to_string()));
    if (loaded->spp > spp)
        return unexpected(ErrorCode::InvalidArgument, str(checkpoint.string(), ": the checkpoint holds ", loaded->spp,
                                                          " spp, more than the ", spp, " asked for"));
    film = std::move(*loaded);
    if (film.spp > 0) kLog.info(str("rank ", rank, ": resuming from ", checkpoint.filename().string(), " at ",
                                    film.spp, " of ", spp, " spp"));
    return checkpoint;
}

// Progress of all ranks on rank 0: every rank sends {its spp done, first message?} to rank 0
// with non-blocking sends after loading its checkpoint and after each pass; rank 0 reads them
// between its own passes and, once done, until every rank has reported all spp. Without MPI
// (or on one rank) only the own film counts.
class RankProgress {
  public:
    // `resumed_spp`: this rank's samples per pixel from its checkpoint.
    RankProgress(int rank, int size, bool mpi, int spp, int resumed_spp, const ProgressCallback& progress)
        : rank_(rank), size_(size), mpi_(mpi), spp_(spp), progress_(progress),
          stage_(size > 1 ? str("rendering (", size, " ranks)") : std::string("rendering")),
          done_(size_t(size), 0), resumed_total_(resumed_spp) {}

    // Whether this rank draws the bar (rank 0, with a callback).
    bool shows() const { return progress_ && rank_ == 0; }

    // The bar: rank 0's `own_spp` plus `own_partial` of the pass in progress, and every other
    // rank's last report.
    void report(int own_spp, int64_t own_partial) const {
        if (!shows()) return;
        int64_t sum = own_partial;
        for (int r = 1; r < size_; ++r) sum += done_[size_t(r)];
        progress_(Progress{stage_, sum + own_spp, int64_t(size_) * spp_, -1, resumed_total_});
    }

    // Samples per pixel reused from checkpoints: this rank's, and on rank 0 every rank's that
    // has reported.
    int64_t resumed_total() const { return resumed_total_; }

#ifdef BRDFKIT_HAVE_MPI
    // Another rank's spp done so far, to rank 0.
    void announce(int own_spp, bool first) {
        if (!mpi_ || rank_ == 0) return;
        send_buffers_.push_back({own_spp, first ? 1 : 0});
        requests_.emplace_back();
        MPI_Isend(send_buffers_.back().data(), 2, MPI_INT, 0, kTagProgress, MPI_COMM_WORLD, &requests_.back());
    }

    // Rank 0: takes the reports that have arrived, without waiting.
    void poll() {
        if (!mpi_ || rank_ != 0) return;
        for (;;) {
            int flag = 0;
            MPI_Status status;
            MPI_Iprobe(MPI_ANY_SOURCE, kTagProgress, MPI_COMM_WORLD, &flag, &status);
            if (!flag) return;
            std::array<int, 2> msg{};
            MPI_Recv(msg.data(), 2, MPI_INT, status.MPI_SOURCE, kTagProgress, MPI_COMM_WORLD, &status);
            take(status, msg);
        }
    }

    // After the last pass. Rank 0: the other ranks' last messages (blocking: a rank that died
    // ends the job through the launcher, which stops this one too); the others: their sends.
    void finish(int own_spp) {
        if (rank_ != 0) {
            MPI_Waitall(int(requests_.size()), requests_.data(), MPI_STATUSES_IGNORE);
            return;
        }
        auto all_done = [&] {
            for (int r = 1; r < size_; ++r)
                if (done_[size_t(r)] < spp_) return false;
            return true;
        };
        while (!all_done()) {
            std::array<int, 2> msg{};
            MPI_Status status;
            MPI_Recv(msg.data(), 2, MPI_INT, MPI_ANY_SOURCE, kTagProgress, MPI_COMM_WORLD, &status);
            take(status, msg);
            report(own_spp, 0);
        }
    }
#else
    void announce(int, bool) {}
    void poll() {}
#endif

  private:
#ifdef BRDFKIT_HAVE_MPI
    void take(const MPI_Status& status, const std::array<int, 2>& msg) {
        done_[size_t(status.MPI_SOURCE)] = msg[0];
        if (msg[1] && !started_[size_t(status.MPI_SOURCE)]) {
            started_[size_t(status.MPI_SOURCE)] = true;
            resumed_total_ += msg[0];
        }
    }
#endif
    int rank_, size_;
    bool mpi_;
    int spp_;
    ProgressCallback progress_;
    std::string stage_;
    std::vector<int64_t> done_;  // rank 0: every other rank's last report
    int64_t resumed_total_;
#ifdef BRDFKIT_HAVE_MPI
    std::deque<std::array<int, 2>> send_buffers_;  // deque: elements never move while in flight
    std::vector<MPI_Request> requests_;
    std::vector<bool> started_ = std::vector<bool>(size_t(size_), false);  // rank 0: first report taken
#endif
};

// How this rank's samples per pixel are rendered: in `passes` passes, each checkpointed when
// `checkpoint` is set, with the test hook's failure.
struct PassPlan {
    int passes = 1;
    std::filesystem::path checkpoint;  // "" = none
    FilmKey key;                       // the checkpoint's key
    int rank = 0;
    std::pair<int, int> failure;       // injected_failure()
};

// Renders the passes of `plan` that are not in `film` yet (a resumed film skips the passes it
// holds), reporting after each.
Result<void> render_passes(const RenderScene& scene, const RenderOptions& options, const PassPlan& plan, Film& film,
                           RankProgress& progress) {
    const int spp = options.spp;
    auto boundary = [&](int k) { return int(int64_t(k) * spp / plan.passes); };
    const auto [fail_rank, fail_after] = plan.failure;
    int passes_done = 0;
    auto maybe_fail = [&]() -> Result<void> {
        if (fail_rank == plan.rank && passes_done == fail_after)
            return unexpected(ErrorCode::InvalidArgument,
                              str("failure injected by BRDFKIT_TEST_FAIL_RANK after ", passes_done, " passes (test hook)"));
        return {};
    };
    for (int k = 1; k <= plan.passes; ++k) {
        const int s1 = boundary(k);
        if (s1 <= film.spp) continue;  // resumed past this pass
        BRDFKIT_TRY(maybe_fail());
        const int s0 = film.spp;
        // Rank 0's own pass in progress, as the share of its tiles done × the pass's spp
        // (film.spp is still s0 while the pass runs).
        ProgressCallback inner;
        if (progress.shows())
            inner = [&, s0, s1](const Progress& p) {
                progress.report(film.spp, p.total > 0 ? int64_t(s1 - s0) * p.done / p.total : 0);
            };
        BRDFKIT_TRY(render_samples(scene, options, s0, s1, film, inner));
        if (!plan.checkpoint.empty()) BRDFKIT_TRY(write_film_file(film, plan.key, plan.checkpoint));
        ++passes_done;
        progress.announce(film.spp, false);
        progress.poll();
        progress.report(film.spp, 0);
    }
    return maybe_fail();  // a failure asked for after the last pass
}

#ifdef BRDFKIT_HAVE_MPI
// Rank 0 gets the sums of every rank's film (each pixel is non-zero on one rank only), the
// rays and threads summed, and the longest render time. Returns the wall time it took.
double reduce_films(Film& film, bool root) {
    const double t0 = MPI_Wtime();
    reduce_to_root(film.radiance_sum, MPI_DOUBLE, root);
    reduce_to_root(film.luminance_sq_sum, MPI_DOUBLE, root);
    reduce_to_root(film.shadow_sum, MPI_DOUBLE, root);
    reduce_to_root(film.catcher_hits, MPI_INT32_T, root);
    int64_t rays = film.rays;
    int threads = film.threads;
    double seconds = film.seconds;
    MPI_Reduce(root ? MPI_IN_PLACE : &rays, root ? &rays : nullptr, 1, MPI_INT64_T, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(root ? MPI_IN_PLACE : &threads, root ? &threads : nullptr, 1, MPI_INT, MPI_SUM, 0, MPI_COMM_WORLD);
    MPI_Reduce(root ? MPI_IN_PLACE : &seconds, root ? &seconds : nullptr, 1, MPI_DOUBLE, MPI_MAX, 0, MPI_COMM_WORLD);
    const double reduce_seconds = MPI_Wtime() - t0;
    if (root) {
        film.rays = rays;
        film.threads = threads;
        film.seconds = seconds;
    }
    return reduce_seconds;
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
    auto checkpoint = resume_from_checkpoint(job, key, rank_, size_, spp, film);
    if (!checkpoint) return checkpoint.error();
    RankProgress ranks_progress(rank_, size_, mpi_, spp, film.spp, progress);
    ranks_progress.announce(film.spp, true);
    ranks_progress.poll();
    ranks_progress.report(film.spp, 0);
    const PassPlan plan{std::clamp(job.passes, 1, spp), *checkpoint, key, rank_, injected_failure()};
    BRDFKIT_TRY(render_passes(scene, options, plan, film, ranks_progress));

    RankRenderOutcome out;
    out.root = root();
    out.ranks = size_;
#ifdef BRDFKIT_HAVE_MPI
    if (mpi_) {
        ranks_progress.finish(film.spp);
        out.render_seconds = elapsed();
        out.reduce_seconds = reduce_films(film, root());
        if (!root()) return out;
    }
#endif
    if (!mpi_) out.render_seconds = elapsed();
    film.share = TileShare{};  // the merged film covers the whole image
    out.resumed_spp = ranks_progress.resumed_total();
    out.film = std::move(film);
    return out;
}

}  // namespace brdfkit::cli
