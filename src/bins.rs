//! Items spread over numbered cells by a counting sort, stored compressed: the cells' items
//! side by side in one list, with each cell's start (CSR). The inside test bins its points
//! into columns this way. A leaf: it uses nothing of the crate.

/// The items of each cell.
#[derive(Debug, Clone, Default)]
pub struct Bins {
    /// Per cell, the start of its items in `items`; one more than the cells.
    pub starts: Vec<u32>,
    /// The items, cell after cell, each cell's in the order `each` gave them.
    pub items: Vec<u32>,
}

impl Bins {
    /// Bins over `cells` cells; `each` calls its argument with (item, cell) for every cell of
    /// every item, the same pairs in the same order each time it is called (twice: once to
    /// count, once to fill).
    pub fn new(cells: usize, each: impl Fn(&mut dyn FnMut(u32, usize))) -> Bins {
        let mut starts = vec![0u32; cells + 1];
        each(&mut |_, c| starts[c + 1] += 1);
        for i in 1..starts.len() {
            starts[i] += starts[i - 1];
        }
        let mut items = vec![0u32; starts[cells] as usize];
        let mut fill = starts.clone();
        each(&mut |item, c| {
            items[fill[c] as usize] = item;
            fill[c] += 1;
        });
        Bins { starts, items }
    }

    /// The items of cell `c`.
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.items[self.span(c, c)]
    }

    /// Where the items of cells `first` to `last` (both included) lie in `items`: side by
    /// side, cell after cell.
    pub fn span(&self, first: usize, last: usize) -> std::ops::Range<usize> {
        self.starts[first] as usize..self.starts[last + 1] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn items_land_in_their_cells_in_order() {
        let pairs = [(0u32, 2usize), (1, 0), (2, 2), (3, 1), (3, 2)];
        let bins = Bins::new(4, |f| pairs.iter().for_each(|&(i, c)| f(i, c)));
        assert_eq!(bins.cell(0), &[1]);
        assert_eq!(bins.cell(1), &[3]);
        assert_eq!(bins.cell(2), &[0, 2, 3]);
        assert_eq!(&bins.items[bins.span(1, 2)], &[3, 0, 2, 3]);
        assert!(bins.cell(3).is_empty());
        assert_eq!(bins.starts.len(), 5);
    }
}
