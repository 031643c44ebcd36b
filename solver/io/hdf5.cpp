#include "solver/io/hdf5.h"

#include <stdexcept>

namespace tetragel::h5 {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw std::runtime_error("HDF5 " + path + ": " + what);
}

// HDF5 prints its own error stack by default; we report errors ourselves.
void silence() {
  static const bool once = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)once;
}

template <typename T>
void write_impl(hid_t file, const std::string& path, const std::string& name, const T* data,
                const std::vector<hsize_t>& dims, hid_t type) {
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  if (space < 0) fail(path, "cannot create dataspace for " + name);
  const hid_t set = H5Dcreate2(file, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (set < 0) {
    H5Sclose(space);
    fail(path, "cannot create dataset " + name);
  }
  const herr_t st = H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(set);
  H5Sclose(space);
  if (st < 0) fail(path, "cannot write dataset " + name);
}

template <typename T>
std::vector<T> read_impl(hid_t file, const std::string& path, const std::string& name, hid_t type,
                         std::vector<hsize_t>* dims_out) {
  const hid_t set = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
  if (set < 0) fail(path, "no dataset " + name);
  const hid_t space = H5Dget_space(set);
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space, dims.data(), nullptr);
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  std::vector<T> out(total);
  const herr_t st = total ? H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) : 0;
  H5Sclose(space);
  H5Dclose(set);
  if (st < 0) fail(path, "cannot read dataset " + name);
  if (dims_out) *dims_out = dims;
  return out;
}

void check_size(const std::string& path, const std::string& name, std::size_t size,
                const std::vector<hsize_t>& dims) {
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total != size) fail(path, "dataset " + name + ": data size does not match its dimensions");
}

}  // namespace

File File::create(const std::string& path) {
  silence();
  const hid_t id = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  if (id < 0) fail(path, "cannot create file");
  return File(id, path);
}

File File::open_read(const std::string& path) {
  silence();
  const hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (id < 0) fail(path, "cannot open file (missing, truncated or not HDF5)");
  return File(id, path);
}

File::File(File&& o) noexcept : id_(o.id_), path_(std::move(o.path_)) { o.id_ = H5I_INVALID_HID; }

File::~File() {
  if (id_ >= 0) H5Fclose(id_);
}

void File::close() {
  if (id_ >= 0) {
    H5Fflush(id_, H5F_SCOPE_GLOBAL);
    const herr_t st = H5Fclose(id_);
    id_ = H5I_INVALID_HID;
    if (st < 0) fail(path_, "cannot close file");
  }
}

void File::create_group(const std::string& name) {
  const hid_t g = H5Gcreate2(id_, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (g < 0) fail(path_, "cannot create group " + name);
  H5Gclose(g);
}

bool File::exists(const std::string& name) const {
  return H5Lexists(id_, name.c_str(), H5P_DEFAULT) > 0;
}

void File::write(const std::string& name, const std::vector<double>& data,
                 const std::vector<hsize_t>& dims) {
  check_size(path_, name, data.size(), dims);
  write_impl(id_, path_, name, data.data(), dims, H5T_NATIVE_DOUBLE);
}

void File::write(const std::string& name, const std::vector<std::int64_t>& data,
                 const std::vector<hsize_t>& dims) {
  check_size(path_, name, data.size(), dims);
  write_impl(id_, path_, name, data.data(), dims, H5T_NATIVE_INT64);
}

void File::write_attribute(const std::string& object, const std::string& name,
                           const std::string& value) {
  const hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);
  H5Tset_cset(type, H5T_CSET_UTF8);
  const hid_t space = H5Screate(H5S_SCALAR);
  const hid_t attr = H5Acreate_by_name(id_, object.c_str(), name.c_str(), type, space, H5P_DEFAULT,
                                       H5P_DEFAULT, H5P_DEFAULT);
  const herr_t st = attr >= 0 ? H5Awrite(attr, type, value.c_str()) : -1;
  if (attr >= 0) H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
  if (st < 0) fail(path_, "cannot write attribute " + object + "@" + name);
}

std::vector<double> File::read_doubles(const std::string& name, std::vector<hsize_t>* dims) const {
  return read_impl<double>(id_, path_, name, H5T_NATIVE_DOUBLE, dims);
}

std::vector<std::int64_t> File::read_ints(const std::string& name, std::vector<hsize_t>* dims) const {
  return read_impl<std::int64_t>(id_, path_, name, H5T_NATIVE_INT64, dims);
}

std::string File::read_attribute(const std::string& object, const std::string& name) const {
  const hid_t attr = H5Aopen_by_name(id_, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (attr < 0) fail(path_, "no attribute " + object + "@" + name);
  const hid_t type = H5Aget_type(attr);
  const std::size_t size = H5Tget_size(type);
  std::string out(size, '\0');
  const hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, size);
  const herr_t st = H5Aread(attr, mem, out.data());
  H5Tclose(mem);
  H5Tclose(type);
  H5Aclose(attr);
  if (st < 0) fail(path_, "cannot read attribute " + object + "@" + name);
  while (!out.empty() && out.back() == '\0') out.pop_back();
  return out;
}

}  // namespace tetragel::h5
