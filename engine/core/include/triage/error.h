// Caller errors: named codes with messages (STYLE.md §5). Internal invariants are debug
// asserts (triage/assert.h), never error codes.
#pragma once

#include <cstdint>
#include <utility>

namespace triage {

// X-macro so that the enum, its names and its messages can never drift apart.
#define TRIAGE_ERRORS(X)                                                                  \
  X(Ok, "no error")                                                                       \
  X(InvalidArgument, "an argument is out of its documented range")                        \
  X(InvalidDescription, "the engine description holds an impossible value")               \
  X(InvalidState, "the call is out of order: an earlier call it needs was not made")      \
  X(ArenaFull, "the arena has no room left for this allocation")                          \
  X(PoolFull, "every slot of the pool is in use")                                         \
  X(StaleHandle, "the handle is invalid or refers to a released slot")                    \
  X(ContainerFull, "the fixed-capacity container is full")                                \
  X(BudgetExceeded, "the take does not fit in the budget")                                \
  X(TexturePoolFull, "the texture pool budget cannot hold this take")                     \
  X(UploadBudgetExceeded, "the per-frame upload budget cannot hold this take")            \
  X(EnvmapSlotsFull, "every environment-map slot is taken")                               \
  X(ElementBudgetExceeded, "the polygon/element budget cannot hold this take")            \
  X(GpuMemoryFull, "the GPU memory budget of this kind of object cannot hold it")         \
  X(SchedulerFull, "the scheduler has no free task slot")                                 \
  X(StagingTooSmall, "the streaming staging ring cannot hold the pack's largest level")   \
  X(FileNotFound, "the file does not exist")                                              \
  X(FileReadFailed, "the file could not be read")                                         \
  X(FileTruncated, "the file ended before the bytes asked for (cut short while in use)")  \
  X(FileWriteFailed, "the file could not be written")                                     \
  X(ImageDecodeFailed, "the image could not be decoded")                                  \
  X(ImageTooLarge, "the image exceeds the pack's size limits")                            \
  X(TextureEncodeFailed, "the texture encoder (ASTC) refused the image")                  \
  X(RayTracerFailed, "the ray tracer (Embree) could not start or build the scene")        \
  X(PackTruncated, "the pack is shorter than its header or section table says")           \
  X(PackBadMagic, "the file is not a Triage pack")                                        \
  X(PackVersionUnsupported, "the pack was written by another format version")             \
  X(PackChecksumMismatch, "a pack checksum does not match its data")                      \
  X(PackCorrupt, "the pack's structure is inconsistent")                                  \
  X(PackTooLarge, "the pack does not fit in the arenas sized by the engine description")  \
  X(PackNotOpen, "the pack reader has no pack open")                                      \
  X(PackUnknownFormat, "the pack stores a texture in a format this engine does not know") \
  X(PackLevelSizeMismatch, "a level's byte count does not match its size and format")     \
  X(FormatUnsupported, "the GL context cannot sample any format the pack stores")         \
  X(DecompressFailed, "compressed pack data could not be decompressed")                   \
  X(GlNoDisplay, "no EGL display could be opened")                                        \
  X(GlNoContext, "no OpenGL ES 3 context could be created")                               \
  X(GlError, "an OpenGL ES call reported an error")                                       \
  X(SceneInvalid, "the scene description is malformed")                                   \
  X(MetricFailed, "the image metric (Butteraugli, libjxl) could not score the images")

enum class Error : uint16_t {
#define TRIAGE_ERROR_ENUM(name, msg) name,
  TRIAGE_ERRORS(TRIAGE_ERROR_ENUM)
#undef TRIAGE_ERROR_ENUM
};

// "PackTruncated"
const char* error_name(Error e);
// "the pack is shorter than its header or section table says"
const char* error_message(Error e);

// A value or an error. Small and allocation-free; T must be default-constructible.
template <class T>
struct Result {
  T value{};
  Error error = Error::Ok;

  Result() = default;
  Result(T v) : value(std::move(v)) {}  // NOLINT(google-explicit-constructor)
  Result(Error e) : error(e) {}         // NOLINT(google-explicit-constructor)

  bool ok() const { return error == Error::Ok; }
  explicit operator bool() const { return ok(); }
};

}  // namespace triage
