#include "orchestrator/stats/result_reader.h"

#include <hdf5.h>

#include <cmath>
#include <mutex>
#include <utility>

namespace tetragel::stats {
namespace {

using Json = nlohmann::json;

// An hid_t closed by the matching H5*close on every path out.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool valid() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what) {
  throw ResultFileError(path.string() + ": " + what);
}

void silence_hdf5_errors() {
  // HDF5 prints its error stack to stderr by default; a missing attribute is an answer here,
  // and the errors are reported as exceptions that name the file.
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

std::optional<std::string> read_string_attribute(hid_t file, const char* name) {
  // By name on "/": a file id is not the root group's id for the plain H5A calls.
  if (H5Aexists_by_name(file, "/", name, H5P_DEFAULT) <= 0) return std::nullopt;
  Handle attr(H5Aopen_by_name(file, "/", name, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  if (!attr.valid()) return std::nullopt;
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (!type.valid() || H5Tget_class(type.get()) != H5T_STRING) return std::nullopt;
  // Read with the attribute's own type: HDF5 has no conversion between the ASCII and UTF-8
  // character sets, and the solver writes UTF-8.
  if (H5Tis_variable_str(type.get()) > 0) {
    char* text = nullptr;
    if (H5Aread(attr.get(), type.get(), &text) < 0 || text == nullptr) return std::nullopt;
    std::string out(text);
    H5free_memory(text);
    return out;
  }
  const std::size_t size = H5Tget_size(type.get());
  std::string out(size, '\0');
  if (H5Aread(attr.get(), type.get(), out.data()) < 0) return std::nullopt;
  const std::size_t end = out.find('\0');
  if (end != std::string::npos) out.resize(end);
  return out;
}

std::string required_attribute(hid_t file, const std::filesystem::path& path, const char* name) {
  auto value = read_string_attribute(file, name);
  if (!value) fail(path, std::string("no string attribute '") + name + "' at the root");
  return std::move(*value);
}

Json json_attribute(hid_t file, const std::filesystem::path& path, const char* name) {
  const std::string text = required_attribute(file, path, name);
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    fail(path, std::string("attribute '") + name + "' is not JSON: " + e.what());
  }
}

std::vector<double> read_doubles(hid_t file, const std::filesystem::path& path, const char* name) {
  if (H5Lexists(file, name, H5P_DEFAULT) <= 0) fail(path, std::string("no dataset ") + name);
  Handle set(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
  if (!set.valid()) fail(path, std::string("cannot open dataset ") + name);
  Handle space(H5Dget_space(set.get()), H5Sclose);
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  if (n < 0) fail(path, std::string("cannot read the size of ") + name);
  std::vector<double> out(static_cast<std::size_t>(n));
  if (n > 0 &&
      H5Dread(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
    fail(path, std::string("cannot read dataset ") + name);
  }
  return out;
}

hid_t open_result(const std::filesystem::path& path) {
  silence_hdf5_errors();
  if (!std::filesystem::is_regular_file(path)) fail(path, "no such file");
  if (H5Fis_hdf5(path.c_str()) <= 0) fail(path, "not an HDF5 file (truncated or corrupt?)");
  Handle access(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
#if H5_VERSION_GE(1, 10, 7)
  // Results are read after they were renamed into place and never written again, so HDF5's
  // advisory file lock protects nothing here, and it fails on some network file systems.
  H5Pset_file_locking(access.get(), false, true);
#endif
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access.get());
  if (file < 0) fail(path, "cannot be opened as HDF5 (truncated or corrupt?)");
  return file;
}

}  // namespace

ResultFile read_result_file(const std::filesystem::path& path) {
  Handle file(open_result(path), H5Fclose);

  ResultFile r;
  r.kind = required_attribute(file.get(), path, "kind");
  r.solver_version = required_attribute(file.get(), path, "solver_version");
  r.config = json_attribute(file.get(), path, "config");
  if (r.kind == "scene") return r;
  if (r.kind != "bead") fail(path, "kind '" + r.kind + "' is neither a bead nor a scene result");

  const std::string seed = required_attribute(file.get(), path, "seed");
  try {
    std::size_t used = 0;
    r.seed = std::stoull(seed, &used);
    if (used != seed.size()) throw std::invalid_argument(seed);
  } catch (const std::exception&) {
    fail(path, "attribute 'seed' is not an unsigned integer: '" + seed + "'");
  }
  r.derived = json_attribute(file.get(), path, "derived");
  r.packing_stats = json_attribute(file.get(), path, "packing_stats");
  r.preparation = json_attribute(file.get(), path, "preparation");
  r.curve_strain = read_doubles(file.get(), path, "/curve/strain");
  r.curve_force = read_doubles(file.get(), path, "/curve/force");
  if (r.curve_strain.size() != r.curve_force.size()) {
    fail(path, "/curve/strain has " + std::to_string(r.curve_strain.size()) +
                   " points, /curve/force " + std::to_string(r.curve_force.size()));
  }
  return r;
}

BeadSeries read_bead_series(const std::filesystem::path& path) {
  Handle file(open_result(path), H5Fclose);
  const std::string kind = required_attribute(file.get(), path, "kind");
  if (kind != "bead") fail(path, "a " + kind + " result has no bead series");
  BeadSeries s;
  s.time_s = read_doubles(file.get(), path, "/series/time");
  s.top_wall_z_m = read_doubles(file.get(), path, "/series/top_wall_z");
  s.bottom_wall_z_m = read_doubles(file.get(), path, "/series/bottom_wall_z");
  s.force_n = read_doubles(file.get(), path, "/series/force");
  s.strain = read_doubles(file.get(), path, "/series/strain");
  // The phase is written as integers; HDF5 converts them to double on reading.
  for (const double p : read_doubles(file.get(), path, "/series/phase")) {
    s.phase.push_back(static_cast<int>(std::lround(p)));
  }
  const std::size_t n = s.time_s.size();
  for (const std::size_t m : {s.top_wall_z_m.size(), s.bottom_wall_z_m.size(), s.force_n.size(),
                              s.strain.size(), s.phase.size()}) {
    if (m != n) {
      fail(path, "/series datasets differ in length (" + std::to_string(n) + " times, " +
                     std::to_string(m) + " samples of another series)");
    }
  }
  return s;
}

}  // namespace tetragel::stats
