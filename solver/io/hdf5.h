#pragma once
// A thin RAII layer over the HDF5 C API: files, groups, double/int datasets, string attributes.
// Errors become std::runtime_error naming the file and the object.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace tetragel::h5 {

class File {
 public:
  static File create(const std::string& path);  // truncates
  static File open_read(const std::string& path);
  File(File&& other) noexcept;
  File& operator=(File&&) = delete;
  File(const File&) = delete;
  ~File();

  void create_group(const std::string& name);
  bool exists(const std::string& name) const;
  // dims: e.g. {n, 3}; data row-major, size = product of dims.
  void write(const std::string& name, const std::vector<double>& data,
             const std::vector<hsize_t>& dims);
  void write(const std::string& name, const std::vector<std::int64_t>& data,
             const std::vector<hsize_t>& dims);
  void write_attribute(const std::string& object, const std::string& name,
                       const std::string& value);
  std::vector<double> read_doubles(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::vector<std::int64_t> read_ints(const std::string& name, std::vector<hsize_t>* dims = nullptr) const;
  std::string read_attribute(const std::string& object, const std::string& name) const;
  // Flushes and closes; call before renaming a file into place.
  void close();
  const std::string& path() const { return path_; }

 private:
  File(hid_t id, std::string path) : id_(id), path_(std::move(path)) {}
  hid_t id_ = H5I_INVALID_HID;
  std::string path_;
};

}  // namespace tetragel::h5
