#include "emission_inputs.hpp"

#include <string>

#include "bnr/error.hpp"

namespace bnr {

int emission_inputs(bool emission, bool emission_second_moment, bool converged_emission, const char* owner) {
    const std::string o = owner;
    if (emission_second_moment && !emission)
        throw Error(ErrorCode::InvalidArgument,
                    o + "::emission_second_moment given without " + o +
                        "::emission: the frame's emission mean is needed to take the emission out of M1");
    if (emission && !emission_second_moment)
        throw Error(ErrorCode::InvalidArgument,
                    o + "::emission given without " + o +
                        "::emission_second_moment: both are needed to take the emission out of M1 and M2");
    if (converged_emission && !emission)
        throw Error(ErrorCode::InvalidArgument,
                    o + "::converged_emission given without " + o + "::emission and " + o +
                        "::emission_second_moment: bnr adds the converged emission back in place of the frame's, "
                        "so the frame's must be given to be taken out first");
    return (emission ? kEmissionOfFrame : 0) | (converged_emission ? kEmissionConverged : 0);
}

}  // namespace bnr
