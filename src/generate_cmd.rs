//! `tandem scene generate`: a random assembly line on the desk ([`tandem_lab::generate`]),
//! written as a self-contained scene folder.

use tandem_lab::generate::generate;
pub use tandem_lab::generate::Request;

use crate::UsageError;

pub fn run(r: Request) -> Result<(), UsageError> {
    let g = generate(r, &mut |n, path| {
        eprintln!(
            "wrote {n} demonstrations of the efficient worker to {}",
            path.display()
        )
    })?;
    eprintln!(
        "wrote {} ({} actions, {} for the human alone)",
        g.scene.display(),
        g.actions,
        g.human_only
    );
    Ok(())
}
