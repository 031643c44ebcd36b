#include "orchestrator/recordings/repository.h"

#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/metadata.h"
#include "solver/version.h"

namespace tetragel::recordings {
namespace {

std::optional<std::int64_t> find_set(store::Database& db, const std::string& name) {
  store::Statement query = db.prepare("SELECT id FROM recording_sets WHERE name = ?1");
  query.bind(1, name);
  if (!query.step()) return std::nullopt;
  return query.column_int64(0);
}

std::string known_sets(store::Database& db) {
  std::string names;
  store::Statement query = db.prepare("SELECT name FROM recording_sets ORDER BY name");
  while (query.step()) {
    if (!names.empty()) names += ", ";
    names += query.column_text(0);
  }
  return names.empty() ? "none" : names;
}

}  // namespace

std::int64_t save_recording_set(store::Database& db, const RecordingSet& set, bool replace) {
  store::Transaction transaction(db);
  if (const auto existing = find_set(db, set.name)) {
    if (!replace) {
      throw InvalidInput("a recording set named '" + set.name +
                         "' is already in the database (use --replace to overwrite it)");
    }
    db.prepare("DELETE FROM recording_sets WHERE id = ?1").bind(1, *existing).run();
  }
  store::Statement insert_set = db.prepare(
      "INSERT INTO recording_sets (name, synthetic, description, source_dir, manifest_file, "
      "manifest_sha256, manifest_json, imported_at, tetragel_version) VALUES (?1, ?2, ?3, ?4, ?5, "
      "?6, ?7, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), ?8)");
  insert_set.bind(1, set.name)
      .bind(2, set.synthetic ? 1 : 0)
      .bind(3, set.description)
      .bind(4, set.source_dir.string())
      .bind(5, set.manifest_file)
      .bind(6, set.manifest_sha256);
  if (set.manifest.is_null()) {
    insert_set.bind_null(7);
  } else {
    insert_set.bind(7, set.manifest.dump());
  }
  insert_set.bind(8, std::string(kSolverVersion) + " (" + kSolverBuild + ")");
  insert_set.run();
  const std::int64_t set_id = db.last_insert_rowid();

  store::Statement insert_recording = db.prepare(
      "INSERT INTO recordings (set_id, file_name, file_sha256, metadata_file, metadata_sha256, "
      "replicate, rate_mm_s, protocol, target_strain, hold_time_s, precompression_speed_mm_s, "
      "batch, age_days, measured_diameter_mm, start_height_mm, displacement_kind, sample_count, "
      "metadata_json) VALUES (:set, :file, :sha, :meta_file, :meta_sha, :replicate, :rate, "
      ":protocol, :target, :hold, :pre, :batch, :age, :diameter, :start, :kind, :n, :json)");
  store::Statement insert_sample = db.prepare(
      "INSERT INTO recording_samples (recording_id, sample, time_s, displacement_mm, force_n) "
      "VALUES (?1, ?2, ?3, ?4, ?5)");
  for (const Recording& r : set.recordings) {
    const RecordingMetadata& m = r.metadata;
    insert_recording.reset();
    insert_recording.bind(":set", set_id)
        .bind(":file", r.file_name)
        .bind(":sha", r.file_sha256)
        .bind(":meta_file", r.metadata_file)
        .bind(":meta_sha", r.metadata_sha256)
        .bind(":replicate", m.replicate)
        .bind(":rate", m.rate_mm_s)
        .bind(":protocol", std::string(to_string(m.protocol.kind)))
        .bind(":target", m.protocol.target_strain)
        .bind(":hold", m.protocol.hold_time_s)
        .bind(":pre", m.precompression_speed_mm_s)
        .bind(":batch", m.batch)
        .bind(":age", m.age_days)
        .bind(":diameter", m.measured_diameter_mm)
        .bind(":start", m.start_height_mm)
        .bind(":kind", std::string(to_string(m.displacement)))
        .bind(":n", static_cast<std::int64_t>(r.samples.size()))
        .bind(":json", r.metadata_json.dump());
    insert_recording.run();
    const std::int64_t recording_id = db.last_insert_rowid();
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      insert_sample.reset();
      insert_sample.bind(1, recording_id)
          .bind(2, static_cast<std::int64_t>(i))
          .bind(3, r.samples.time_s[i])
          .bind(4, r.samples.displacement_mm[i])
          .bind(5, r.samples.force_n[i]);
      insert_sample.run();
    }
  }
  transaction.commit();
  return set_id;
}

RecordingSet load_recording_set(store::Database& db, const std::string& name) {
  store::Statement query = db.prepare(
      "SELECT id, synthetic, description, source_dir, manifest_file, manifest_sha256, "
      "manifest_json FROM recording_sets WHERE name = ?1");
  query.bind(1, name);
  if (!query.step()) {
    throw InvalidInput("no recording set named '" + name + "' in " + db.path().string() +
                       " (known: " + known_sets(db) + ")");
  }
  RecordingSet set;
  const std::int64_t set_id = query.column_int64(0);
  set.name = name;
  set.synthetic = query.column_int64(1) != 0;
  set.description = query.column_optional_text(2);
  set.source_dir = query.column_text(3);
  set.manifest_file = query.column_optional_text(4);
  set.manifest_sha256 = query.column_optional_text(5);
  if (const auto manifest = query.column_optional_text(6)) {
    set.manifest = nlohmann::json::parse(*manifest);
  }

  store::Statement recordings = db.prepare(
      "SELECT id, file_name, file_sha256, metadata_file, metadata_sha256, metadata_json, "
      "sample_count FROM recordings WHERE set_id = ?1 ORDER BY protocol, rate_mm_s, replicate, id");
  recordings.bind(1, set_id);
  store::Statement samples = db.prepare(
      "SELECT time_s, displacement_mm, force_n FROM recording_samples WHERE recording_id = ?1 "
      "ORDER BY sample");
  while (recordings.step()) {
    Recording r;
    r.file_name = recordings.column_text(1);
    r.file_sha256 = recordings.column_text(2);
    r.metadata_file = recordings.column_optional_text(3);
    r.metadata_sha256 = recordings.column_optional_text(4);
    r.metadata_json = nlohmann::json::parse(recordings.column_text(5));
    r.metadata = metadata_from_json(r.metadata_json);
    r.samples.reserve(static_cast<std::size_t>(recordings.column_int64(6)));
    samples.reset();
    samples.bind(1, recordings.column_int64(0));
    while (samples.step()) {
      r.samples.push_back(samples.column_double(0), samples.column_double(1),
                          samples.column_double(2));
    }
    set.recordings.push_back(std::move(r));
  }
  return set;
}

std::vector<StoredSet> list_recording_sets(store::Database& db) {
  std::vector<StoredSet> sets;
  store::Statement query = db.prepare(
      "SELECT s.id, s.name, s.synthetic, s.description, s.source_dir, s.imported_at, "
      "s.tetragel_version, (SELECT count(*) FROM recordings r WHERE r.set_id = s.id) "
      "FROM recording_sets s ORDER BY s.name");
  store::Statement rates =
      db.prepare("SELECT DISTINCT rate_mm_s FROM recordings WHERE set_id = ?1 ORDER BY 1");
  while (query.step()) {
    StoredSet s;
    s.id = query.column_int64(0);
    s.name = query.column_text(1);
    s.synthetic = query.column_int64(2) != 0;
    s.description = query.column_optional_text(3);
    s.source_dir = query.column_text(4);
    s.imported_at = query.column_text(5);
    s.tetragel_version = query.column_text(6);
    s.recordings = static_cast<int>(query.column_int64(7));
    rates.reset();
    rates.bind(1, s.id);
    while (rates.step()) s.rates_mm_s.push_back(rates.column_double(0));
    sets.push_back(std::move(s));
  }
  return sets;
}

bool delete_recording_set(store::Database& db, const std::string& name) {
  store::Transaction transaction(db);
  db.prepare("DELETE FROM recording_sets WHERE name = ?1").bind(1, name).run();
  const bool deleted = db.changes() > 0;
  transaction.commit();
  return deleted;
}

}  // namespace tetragel::recordings
