#pragma once
// The contact point, as the paper finds it (section 2.1.2/2.1.4): the running average of the
// force crosses a trigger value and keeps rising; everything before is pre-contact. The
// trigger point lies after the true first touch (at the trigger force the bead is already
// compressed by a few percent at slow rates), so hertz.h refines it to the onset of the Hertz
// law; this file holds only the trigger rule itself.
#include <cstddef>
#include <optional>
#include <span>

namespace tetragel::recordings {

struct ContactOptions {
  // Running-average length [samples]. 11 samples (22 ms at 500 Hz) bring the averaged noise of
  // the instrument (1 mN quantisation plus ~0.3 mN noise, sigma ~0.4 mN) down to ~0.13 mN and
  // span only 66 um even at 3 mm/s.
  std::size_t window = 11;
  // Trigger above the baseline [N]. 2 mN is 15 sigma of the averaged noise (no false trigger
  // on noise or on the start-of-motion ringing), yet reached within ~4% strain by the softest
  // beads of the paper (190 kPa at 0.1 mm/s).
  double trigger_n = 0.002;
  // The baseline is the median force of the first samples (the pre-contact segment), so a
  // tare offset of the load cell does not move the trigger.
  std::size_t baseline_samples = 25;
};

struct TriggerPoint {
  std::size_t index = 0;    // first sample whose running average exceeds baseline + trigger
  double baseline_n = 0.0;  // subtracted from all forces by the analysis
};

// nullopt when the force never rises consistently above the trigger. "Consistently": the
// running average stays above the trigger for the next `window` samples and ends higher than
// it started, so a noise spike or a ringing half-period does not count.
std::optional<TriggerPoint> find_trigger(std::span<const double> force_n,
                                         const ContactOptions& options);

}  // namespace tetragel::recordings
