//! `tandem demonstrate`: demonstrations of a simulated worker, for a scene's nominal human
//! model ([`tandem_lab::demonstrate`]). The desktop scene's `desktop_demonstrations.csv` was
//! made by
//! `tandem demonstrate --worker efficient --trials 24 --seed 0 --out scenes/desktop_demonstrations.csv`.

use std::path::Path;

use tandem_lab::demonstrate::demonstrations;
pub use tandem_lab::demonstrate::Recording;

use crate::UsageError;

pub fn run(scene: &Path, worker: &str, rec: Recording, out: &Path) -> Result<(), UsageError> {
    let n = demonstrations(scene, worker, rec, out)?;
    eprintln!(
        "wrote {n} demonstrations of the {worker} worker to {}",
        out.display()
    );
    Ok(())
}
