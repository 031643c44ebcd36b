#pragma once
// The one table of contact-law keywords, per slot. Adding a law: write it in laws.h, add its
// enumerator and its row here, and dispatch it in solver/engine/forces.cpp.
#include <array>
#include <optional>
#include <string_view>

#include "solver/contact/laws.h"

namespace tetragel::contact {

enum class NormalKind { kHertz };
enum class TangentialKind { kNone, kHistory };
enum class CohesionKind { kNone, kTruncatedHarmonic };
enum class BondViscosityKind { kNone, kMaxwell };
enum class DrainageKind { kNone, kDarcy };

template <typename Kind>
struct LawEntry {
  std::string_view keyword;
  Kind kind;
  std::string_view description;
};

inline constexpr std::array kNormalLaws = {LawEntry<NormalKind>{
    "hertz", NormalKind::kHertz, "Hertz with restitution damping (LIGGGHTS hertz)"}};
inline constexpr std::array kTangentialLaws = {
    LawEntry<TangentialKind>{"none", TangentialKind::kNone, "frictionless"},
    LawEntry<TangentialKind>{
        "history", TangentialKind::kHistory,
        "incremental Mindlin spring, Coulomb limit (LIGGGHTS tangential history)"}};
inline constexpr std::array kRollingLaws = {
    LawEntry<RollingKind>{"none", RollingKind::kNone, "no rolling resistance"},
    LawEntry<RollingKind>{"epsd", RollingKind::kEpsd, "elastic-plastic spring-dashpot (Ai et al.)"},
    LawEntry<RollingKind>{"epsd2", RollingKind::kEpsd2,
                          "elastic-plastic spring, kr = kt R*^2, no damping (Iwashita & Oda)"}};
inline constexpr std::array kCohesionLaws = {
    LawEntry<CohesionKind>{"none", CohesionKind::kNone, "no cohesion"},
    LawEntry<CohesionKind>{
        "truncated_harmonic", CohesionKind::kTruncatedHarmonic,
        "truncated harmonic attraction, normalised centre distance (paper Eq. 6-7)"}};

// The mechanisms of docs/mechanisms.md, off by default.
inline constexpr std::array kBondViscosityLaws = {
    LawEntry<BondViscosityKind>{"none", BondViscosityKind::kNone, "elastic bonds"},
    LawEntry<BondViscosityKind>{
        "maxwell", BondViscosityKind::kMaxwell,
        "Maxwell element (spring in series with a dashpot) beside the cohesion"}};
inline constexpr std::array kDrainageLaws = {
    LawEntry<DrainageKind>{"none", DrainageKind::kNone, "no interphase drag"},
    LawEntry<DrainageKind>{
        "darcy", DrainageKind::kDarcy,
        "Darcy interphase drag between fluid and network spheres (permeability, viscosity)"}};

template <typename Kind, std::size_t N>
std::optional<Kind> find_law(const std::array<LawEntry<Kind>, N>& table, std::string_view keyword) {
  for (const auto& e : table)
    if (e.keyword == keyword) return e.kind;
  return std::nullopt;
}

struct ModelSelection {
  NormalKind normal = NormalKind::kHertz;
  TangentialKind tangential = TangentialKind::kHistory;
  RollingKind rolling = RollingKind::kNone;
  CohesionKind cohesion = CohesionKind::kNone;
  BondViscosityKind bond_viscosity = BondViscosityKind::kNone;  // needs cohesion
  DrainageKind drainage = DrainageKind::kNone;
};

}  // namespace tetragel::contact
