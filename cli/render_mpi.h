// render_mpi.h — `brdfkit render` over MPI ranks and with checkpoints (design:
// docs/scaling.md). The only interface to MPI in brdfkit: render_mpi.cpp is the one file
// compiled with mpi.h (BRDFKIT_HAVE_MPI, cli/CMakeLists.txt); nothing here names an MPI type.
//
// Work split: rank r of N renders the image tiles t with t % N == r (film.h's TileShare) for
// every sample 0..spp-1, in passes; rank 0 sums the films (MPI_Reduce, MPI_SUM — exact, since
// each pixel is non-zero on one rank only) and writes the outputs. Each pixel's float64 sums
// run in sample order on one rank exactly as in a single process (integrator.h's
// render_samples), so the image is bit-identical to `brdfkit render` at any rank count.
//
// Checkpoints: after every pass each rank writes DIR/film-rank<r>-of-<N>.bkfilm atomically;
// a rerun with the same scene, seed, settings and rank count resumes from it (the film after a
// resumed render is the same bits as a clean one); any other checkpoint is refused.
//
// Test hook (documented in docs/scaling.md, read only here): BRDFKIT_TEST_FAIL_RANK="R" or
// "R:K" makes rank R fail after K finished (and checkpointed) passes, default 0.
#pragma once
#include <brdfkit/core/progress.h>
#include <brdfkit/core/result.h>
#include <brdfkit/render/film.h>
#include <brdfkit/render/integrator.h>

#include <filesystem>
#include <memory>
#include <string>

namespace brdfkit::cli {

// Whether this brdfkit was built with MPI.
bool mpi_built();
// The rank count that a launcher announced in the environment (Open MPI's mpirun/mpiexec:
// OMPI_COMM_WORLD_SIZE; Slurm's srun and other PMI launchers: PMI_SIZE); 0 when started plainly.
int mpi_launch_size();
// The message for --mpi or a launch under mpirun in a build without MPI.
inline constexpr const char* kBuiltWithoutMpi = "built without MPI: install libopenmpi-dev and reconfigure";

struct RankRenderOptions {
    std::filesystem::path checkpoint_dir;  // "" = no checkpoints
    FilmKey key;                           // scene hash and seed (settings_hash is filled in)
    int passes = 16;                       // the spp are split into this many passes (at most spp)
};

struct RankRenderOutcome {
    bool root = true;              // rank 0: holds the whole film and writes the outputs
    Film film;                     // rank 0: the merged film of every rank; others: empty
    int ranks = 1;
    int64_t resumed_spp = 0;       // samples per pixel reused from checkpoints, summed over ranks
    double reduce_seconds = 0;     // rank 0: wall time of the film reduction
    double render_seconds = 0;     // rank 0: wall time from the first pass to the last rank's last pass
};

// The processes of one render: MPI ranks (start(true)) or this process alone (start(false),
// which never touches MPI). Finalizes MPI when destroyed.
class RenderRanks {
  public:
    // use_mpi: MPI_Init_thread (funneled: only the main thread calls MPI); fails with
    // Unsupported (kBuiltWithoutMpi) in a build without MPI.
    [[nodiscard]] static Result<std::unique_ptr<RenderRanks>> start(bool use_mpi);
    ~RenderRanks();
    RenderRanks(const RenderRanks&) = delete;
    RenderRanks& operator=(const RenderRanks&) = delete;

    int rank() const { return rank_; }
    int size() const { return size_; }
    bool root() const { return rank_ == 0; }
    bool uses_mpi() const { return mpi_; }

    // Prints "brdfkit: error: rank R of N failed: MESSAGE" on stderr and ends the whole run
    // (MPI_Abort with exit code 1, which makes the launcher stop every rank; without MPI it
    // exits with 1).
    [[noreturn]] void fail(const std::string& message) const;

    // Renders this rank's share of `options.spp` samples per pixel (options.time_budget_s must
    // be 0) in passes, with checkpoints when asked, and reduces the films to rank 0.
    // `progress` (called on rank 0 only) counts samples per pixel of all ranks: done and total
    // are Σ over ranks. Errors: InvalidArgument, the checkpoint's read/write errors (naming
    // the file), render_samples' errors.
    [[nodiscard]] Result<RankRenderOutcome> render(const RenderScene& scene, const RenderOptions& options,
                                                   const RankRenderOptions& job, const ProgressCallback& progress);

  private:
    RenderRanks() = default;
    int rank_ = 0, size_ = 1;
    bool mpi_ = false;
};

}  // namespace brdfkit::cli
