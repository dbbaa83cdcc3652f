// Oriented-bounding-box overlap test: the cheap filter between the bounding-sphere broad
// phase and the narrow phase (DESIGN.md: it rejects about a third of the sphere candidates).
#pragma once

#include <cstdint>

#include "contact/contact_point.hpp"

namespace bedsim::dem {

/// Whether two oriented boxes overlap, by the separating-axis theorem over the 15 candidate
/// axes (3 face normals of each box, 9 edge cross products; Gottschalk, Lin & Manocha,
/// SIGGRAPH 1996, "OBBTree", section 4; Ericson, Real-Time Collision Detection, 2005, 4.4.1).
/// [in] half_a, half_b: half extents in the body frames, m (Shape::half_extents()); [in] pa,
/// pb: poses; [in,out] cached_axis: the axis (0-14) that separated the pair last time, tried
/// first (temporal coherence: a separated pair usually stays separated along the same axis);
/// rewritten when another axis separates; [in] margin: added to every half extent of both
/// boxes, m (>= 0); [out] gap (optional): when the boxes are apart, their gap along the
/// separating axis, m: a lower bound on the distance between them (0 on a degenerate axis).
/// Returns false only if some axis separates the inflated boxes: never a false negative. Near
/// parallel edges the cross-product axes degenerate; an epsilon of 1e-12 on the rotation's
/// absolute values keeps such axes from separating wrongly.
bool obb_overlap(const Vec3& half_a, const Pose& pa, const Vec3& half_b, const Pose& pb,
                 std::uint8_t& cached_axis, double margin, double* gap = nullptr);

}  // namespace bedsim::dem
