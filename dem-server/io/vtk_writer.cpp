#include "io/vtk_writer.hpp"

#include <fmt/format.h>

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bedsim::dem {

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + tmp + " (is the directory writable?)");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) throw std::runtime_error("write failed for " + tmp + " (disk full?)");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    throw std::runtime_error("cannot rename " + tmp + " to " + path);
  }
}

namespace {

template <class T>
void append_block(std::string& blob, const T* data, std::size_t count) {
  const std::uint64_t bytes = count * sizeof(T);
  blob.append(reinterpret_cast<const char*>(&bytes), sizeof(bytes));
  blob.append(reinterpret_cast<const char*>(data), bytes);
}

}  // namespace

void write_vtp(const std::string& path, const std::vector<Vec3>& points,
               const std::vector<VtkArray>& arrays) {
  const std::size_t n = points.size();
  std::string blob;
  std::ostringstream xml;
  xml << "<?xml version=\"1.0\"?>\n"
      << "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" "
         "header_type=\"UInt64\">\n"
      << "  <PolyData>\n"
      << "    <Piece NumberOfPoints=\"" << n << "\" NumberOfVerts=\"" << n
      << "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  xml << "      <PointData>\n";
  for (const VtkArray& a : arrays) {
    if (a.values.size() != n * static_cast<std::size_t>(a.components)) {
      throw std::invalid_argument(fmt::format("write_vtp: array '{}' has {} values, expected {}",
                                              a.name, a.values.size(), n * a.components));
    }
    xml << "        <DataArray type=\"Float64\" Name=\"" << a.name
        << "\" NumberOfComponents=\"" << a.components << "\" format=\"appended\" offset=\""
        << blob.size() << "\"/>\n";
    append_block(blob, a.values.data(), a.values.size());
  }
  xml << "      </PointData>\n      <Points>\n";
  std::vector<double> xyz(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) xyz[3 * i + d] = points[i][d];
  }
  xml << "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" "
         "format=\"appended\" offset=\""
      << blob.size() << "\"/>\n";
  append_block(blob, xyz.data(), xyz.size());
  xml << "      </Points>\n      <Verts>\n";
  std::vector<std::int64_t> index(n);
  for (std::size_t i = 0; i < n; ++i) index[i] = static_cast<std::int64_t>(i);
  xml << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"appended\" offset=\""
      << blob.size() << "\"/>\n";
  append_block(blob, index.data(), n);
  for (std::size_t i = 0; i < n; ++i) index[i] = static_cast<std::int64_t>(i + 1);
  xml << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"appended\" offset=\""
      << blob.size() << "\"/>\n";
  append_block(blob, index.data(), n);
  xml << "      </Verts>\n    </Piece>\n  </PolyData>\n"
      << "  <AppendedData encoding=\"raw\">\n   _";
  std::string text = xml.str();
  text += blob;
  text += "\n  </AppendedData>\n</VTKFile>\n";
  write_file_atomic(path, text);
}

void PvdCollection::add(double time, const std::string& file) {
  entries_.emplace_back(time, file);
  write();
}

void PvdCollection::load(double until) {
  entries_.clear();
  std::ifstream in(path_);
  std::string line;
  while (std::getline(in, line)) {
    const auto t = line.find("timestep=\"");
    const auto f = line.find("file=\"");
    if (t == std::string::npos || f == std::string::npos) continue;
    const double time = std::stod(line.substr(t + 10));
    const auto f_end = line.find('"', f + 6);
    if (time <= until) entries_.emplace_back(time, line.substr(f + 6, f_end - f - 6));
  }
}

void PvdCollection::write() const {
  std::string text =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" "
      "byte_order=\"LittleEndian\">\n  <Collection>\n";
  for (const auto& [time, file] : entries_) {
    text += fmt::format("    <DataSet timestep=\"{:.17g}\" part=\"0\" file=\"{}\"/>\n", time, file);
  }
  text += "  </Collection>\n</VTKFile>\n";
  write_file_atomic(path_, text);
}

}  // namespace bedsim::dem
