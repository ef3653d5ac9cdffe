// The compiled plants by CorePlant.kind (pusupu.simulation.core_scenario.PLANT_KINDS).

#include "plant.hpp"

#include <stdexcept>
#include <string>

#include "input.hpp"
#include "pinocchio_plant.hpp"

namespace pusupu {

std::unique_ptr<Plant> make_plant(nb::handle plant) {
  const std::string kind = scalar<std::string>(plant, "kind");
  if (kind == PinocchioPlant::kind) return std::make_unique<PinocchioPlant>(plant);
  throw std::invalid_argument("unknown plant kind '" + kind +
                              "': the compiled core has a plant class for 'pinocchio' only");
}

}  // namespace pusupu
